"""The per-process input caches: bounded in bytes, least recently used out first, keyed by
content, and what they hand out cannot be modified by a job."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.cache import LRU, spec_key
from renderer.meshes import MESH_CACHE, load_mesh
from renderer.textures import TEXTURE_CACHE, load_texture
from schemas import Limits
from schemas.mesh import AssetMesh, BuiltinMesh
from schemas.texture import BuiltinTexture


def test_lru_evicts_least_recently_used_by_bytes() -> None:
    made: list[str] = []
    cache: LRU[bytes] = LRU(10, len)

    def make(key: str, size: int) -> bytes:
        def build() -> bytes:
            made.append(key)
            return b"x" * size

        return cache.get_or_make(key, build)

    make("a", 4)
    make("b", 4)
    make("a", 4)  # a hit: now b is the least recently used
    make("c", 4)  # 12 bytes > 10: b goes
    assert made == ["a", "b", "c"] and cache.hits == 1
    assert set(cache.items) == {"a", "c"} and cache.bytes == 8
    make("b", 4)
    assert made == ["a", "b", "c", "b"]
    big = make("huge", 11)  # larger than the whole cache: returned, never stored
    assert len(big) == 11 and "huge" not in cache.items


def test_spec_key_is_by_content() -> None:
    a = BuiltinMesh(builtin="sphere", subdivisions=3)
    assert spec_key(a) == spec_key(BuiltinMesh(builtin="sphere", subdivisions=3))
    assert spec_key(a) != spec_key(BuiltinMesh(builtin="sphere", subdivisions=4))
    asset = AssetMesh(asset="0" * 64, format="obj")
    assert spec_key(asset) != spec_key(AssetMesh(asset="0" * 64, format="ply"))


def test_meshes_and_textures_are_decoded_once_and_read_only() -> None:
    limits = Limits()
    spec = BuiltinMesh(builtin="torus", subdivisions=5)
    hits = MESH_CACHE.hits
    first = load_mesh(spec, limits)
    second = load_mesh(spec, limits)
    assert second is first and MESH_CACHE.hits == hits + 1
    with pytest.raises(ValueError, match="read-only"):
        first.positions[0, 0] = 1.0
    tex_spec = BuiltinTexture(builtin="checker", size=24)
    tex = load_texture(tex_spec, "/textures/t", limits)
    assert load_texture(tex_spec, "/textures/t", limits) is tex
    assert TEXTURE_CACHE.hits >= 1
    with pytest.raises(ValueError, match="read-only"):
        tex.pixels[0, 0, 0] = np.float32(2.0)


def test_acquired_entries_stay_until_unpinned_and_leave_through_release() -> None:
    released: list[bytes] = []
    cache: LRU[bytes] = LRU(8, len, released.append)
    a, made = cache.acquire("a", lambda: b"a" * 4)
    assert made and cache.pins == {"a": 1}
    assert cache.acquire("a", lambda: b"?") == (a, False) and cache.pins == {"a": 2}
    b, _ = cache.acquire("b", lambda: b"b" * 8)  # 12 bytes, both pinned: both stay
    assert set(cache.items) == {"a", "b"} and released == []
    cache.unpin("a")
    cache.unpin("a")  # a unpinned and least recently used: out
    assert released == [a] and set(cache.items) == {"b"} and cache.bytes == 8
    huge, _ = cache.acquire("huge", lambda: b"h" * 9)  # larger than the cache: held, then out
    assert set(cache.items) == {"b", "huge"}
    cache.unpin("huge")
    assert released == [a, huge] and "b" in cache.items  # b is still pinned
    cache.clear()
    assert released == [a, huge, b] and cache.bytes == 0 and not cache.pins
