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
