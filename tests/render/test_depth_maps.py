"""A context keeps its projectors' depth maps between jobs (renderer/gl/depth.py, DESIGN §29):
reused while everything the pass reads is unchanged, rendered again when any of it changes,
the reused frame identical to a fresh one, and an evicted map's GL objects released."""

from __future__ import annotations

import ctypes
import itertools
import random
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from renderer.effects.base import DepthView
from renderer.gl import depth
from renderer.gl.context import get_context
from renderer.gl.depth import DepthMap, DepthMaps, depth_maps
from renderer.gl.raw import _proc
from renderer.meshes import builtin_mesh
from schemas.mesh import BuiltinMesh
from tests.helpers import gl_job

pytestmark = pytest.mark.gl


def scene(**change: Any) -> dict[str, Any]:
    """A torus that shadows itself under an occluding projector, 24², no MSAA; ``change``
    updates the layer (``layer``), the occlusion (``occlusion``) or the scene's other
    fields."""
    layer = {
        "effect": "projector", "texture": "t", "eye": [2.2, 0.6, 0.8], "target": [0, 0, 0],
        "fov_y_deg": 40, "combine": "replace", "border_color": [0.1, 0.1, 0.1, 1],
        "occlusion": {"mode": "depth", "resolution": 64, "filter": "pcf3",
                      **change.pop("occlusion", {})},
        **change.pop("layer", {}),
    }  # fmt: skip
    return {
        "mesh": {"builtin": "torus", "subdivisions": 6},
        "model": {"rotate_deg": [70, 0, 0]},
        "camera": {"eye": [0, 1.2, 3.2], "target": [0, 0, 0]},
        "textures": {"t": {"builtin": "uv-grid", "size": 32}},
        "layers": [layer],
        "output": {"width": 24, "height": 24, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0},
        **change,
    }


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch) -> Iterator[DepthMaps]:
    """The context's depth maps emptied for one test (the process's own put back after)."""
    ctx = get_context()
    maps = DepthMaps(ctx)
    monkeypatch.setitem(depth._maps, id(ctx), maps)
    yield maps
    maps.release()


def frame(doc: dict[str, Any]) -> tuple[np.ndarray, int, int]:
    """Frame 0 of ``doc``, and the depth passes its job drew and the maps it reused."""
    maps = depth_maps(get_context())
    drawn, reused = maps.rendered, maps.reused
    with gl_job(doc) as (job, _, _):
        job.draw(0.0)
        job.finish()
        image = job.read().copy()
    return image, maps.rendered - drawn, maps.reused - reused


def fresh_frame(doc: dict[str, Any], monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    """Frame 0 of ``doc`` with a depth pass of its own (an empty cache for the job)."""
    ctx = get_context()
    with monkeypatch.context() as m:
        maps = DepthMaps(ctx)
        m.setitem(depth._maps, id(ctx), maps)
        try:
            image, drawn, _ = frame(doc)
        finally:
            maps.release()
    assert drawn == 1
    return image


# What the depth map depends on: each changes it, alone or together with any of the others.
CHANGES: dict[str, dict[str, Any]] = {
    "mesh": {"mesh": {"builtin": "torus", "subdivisions": 7}},
    "model": {"model": {"rotate_deg": [64, 0, 0]}},
    "pose": {"layer": {"eye": [2.2, 0.9, 0.8]}},
    "frustum": {"layer": {"fov_y_deg": 34}},
    "resolution": {"occlusion": {"resolution": 48}},
    "slope bias": {"occlusion": {"slope_bias": 3.0}},
}
# What it does not depend on: the camera, the texture, the layer's sampling and strength.
KEEPS: dict[str, dict[str, Any]] = {
    "camera": {"camera": {"eye": [0.3, 1.1, 3.2], "target": [0, 0, 0]}},
    "texture": {"textures": {"t": {"builtin": "checker", "size": 16}}},
    "filter": {"occlusion": {"filter": "pcf5", "bias": 0.01}},
    "strength": {"layer": {"strength": 0.5}},
}


def merged(*changes: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for change in changes:
        for key, value in change.items():
            if key in ("layer", "occlusion"):
                out[key] = {**out.get(key, {}), **value}
            else:
                out[key] = value
    return out


def subsets(names: list[str]) -> Iterator[tuple[str, ...]]:
    for k in range(len(names) + 1):
        yield from itertools.combinations(names, k)


def test_a_second_job_reuses_the_map_and_draws_the_same_frame(
    fresh: DepthMaps, monkeypatch: pytest.MonkeyPatch
) -> None:
    first, drawn, reused = frame(scene())
    assert (drawn, reused) == (1, 0)
    second, drawn, reused = frame(scene())
    assert (drawn, reused) == (0, 1)
    assert np.array_equal(second, first)
    assert np.array_equal(second, fresh_frame(scene(), monkeypatch))
    assert len(fresh.cache.items) == 1 and not fresh.cache.pins  # the jobs let go


@pytest.mark.parametrize("changed", list(subsets(list(CHANGES))), ids="+".join)
def test_every_combination_of_changes_renders_the_map_again(
    changed: tuple[str, ...], fresh: DepthMaps, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every subset of what the pass reads (64 of them), each beside a seeded subset of what
    it does not read: the map is rendered again iff the first subset is not empty, and the
    frame is the one a job with its own depth pass draws, bit for bit."""
    rng = random.Random("+".join(changed))
    kept = [name for name in KEEPS if rng.random() < 0.5]
    frame(scene())
    doc = scene(**merged(*(CHANGES[c] for c in changed), *(KEEPS[k] for k in kept)))
    image, drawn, reused = frame(doc)
    assert (drawn, reused) == ((1, 0) if changed else (0, 1)), kept
    assert np.array_equal(image, fresh_frame(doc, monkeypatch)), kept


def gl_alive(obj: Any) -> bool:
    """Whether the GL still has the texture or framebuffer (glIsTexture / glIsFramebuffer)."""
    name = b"glIsTexture" if "Texture" in type(obj).__name__ else b"glIsFramebuffer"
    return bool(ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(_proc(name))(obj.glo))


def alive(m: DepthMap) -> tuple[bool, bool]:
    return gl_alive(m.texture), gl_alive(m.framebuffer)


def test_eviction_releases_the_map_but_never_one_a_job_holds(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A cache that holds one 64² map: a second map evicts the first and releases its
    texture and framebuffer, unless a job still draws with it (then it goes when the job
    lets go); releasing the cache (the context going) releases the rest."""
    ctx = get_context()
    maps = DepthMaps(ctx, max_bytes=64 * 64 * 4)
    monkeypatch.setitem(depth._maps, id(ctx), maps)
    with gl_job(scene()) as (job, _, _):
        (key_a,) = job.held_depth
        a = maps.cache.items[key_a][0]
        assert alive(a) == (True, True)
        with gl_job(scene(layer={"fov_y_deg": 30})) as (other, _, _):
            (key_b,) = other.held_depth
            b = maps.cache.items[key_b][0]
            assert alive(a) == alive(b) == (True, True)  # both held: over the cap for now
        assert alive(b) == (False, False) and key_b not in maps.cache.items  # a still held
        assert alive(a) == (True, True)
    assert alive(a) == (True, True) and maps.cache.bytes == a.nbytes  # fits: kept
    with gl_job(scene(layer={"fov_y_deg": 30})):
        pass
    assert alive(a) == (False, False) and key_a not in maps.cache.items
    (c,) = (value for value, _ in maps.cache.items.values())
    assert alive(c) == (True, True)
    maps.release()
    assert alive(c) == (False, False) and maps.cache.bytes == 0
    assert ctx.error == "GL_NO_ERROR"


def test_a_map_larger_than_the_cache_is_drawn_with_then_released() -> None:
    ctx = get_context()
    maps = DepthMaps(ctx, max_bytes=1024)
    mesh = builtin_mesh(BuiltinMesh(builtin="torus", subdivisions=4))
    view = DepthView(np.eye(4), 32, 2.0)
    with gl_job(scene()) as (job, _, _):
        key, m = maps.acquire(view, mesh, job.vertex_array)
        assert alive(m) == (True, True) and maps.rendered == 1
        maps.unpin(key)
    assert alive(m) == (False, False) and not maps.cache.items


CLOSE = """
import moderngl
from renderer.gl import depth
from renderer.gl.context import close_context, get_context
from tests.render.test_depth_maps import frame, scene

first, drawn, _ = frame(scene())
ctx = get_context()
(kept,) = (m for m, _ in depth.depth_maps(ctx).cache.items.values())
close_context()
assert isinstance(kept.texture.mglo, moderngl.InvalidObject), "texture kept"
assert isinstance(kept.framebuffer.mglo, moderngl.InvalidObject), "framebuffer kept"
assert id(ctx) not in depth._maps
again, drawn_again, reused = frame(scene())  # a new context: its own pass, the same frame
assert get_context() is not ctx and (drawn, drawn_again, reused) == (1, 1, 0)
assert (again == first).all()
print("ok")
"""


def test_the_maps_go_with_the_context() -> None:
    """``close_context`` (a worker's last act) releases the kept maps' GL objects and forgets
    them; a new context draws its own (in a child process: this one keeps its context)."""
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", CLOSE], cwd=root, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
