"""DESIGN §12's hard cases for the environment layer: directions on cube edges and corners,
z = 0 for the paraboloid, the equirect's poles and wrap, zero normals, mirrored and singular
model matrices, the eye on the surface, huge angles. In float64 (Hypothesis around each) and
on the GPU: finite frames (no NaN, no Inf), unit directions, coordinates inside their maps."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from renderer import envmaps
from renderer.render import texcoords_only
from schemas import parse_scene
from tests.stability.test_gpu_stability import frame_is_finite

SETTINGS = settings(max_examples=300, deadline=None, database=None)
MAPPINGS = ["equirect", "cube", "dual_paraboloid"]
S = 1 / math.sqrt(2)
T = 1 / math.sqrt(3)
# normals on the seams: cube edges and corners, the paraboloid rim (z = 0), the poles, the
# equirect wrap (+Z: s = 0 | 1), and zero
HARD_NORMALS = [
    [S, S, 0], [S, 0, S], [0, S, -S], [-S, -S, 0], [T, T, T], [-T, T, -T], [T, -T, -T],
    [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [0.6, 0.8, 0], [0, 0, 0],
]  # fmt: skip


def on_seams(d: np.ndarray) -> None:
    for mapping in (*MAPPINGS, "sphere"):
        st_, face = envmaps.lookup(mapping, d)
        assert np.isfinite(st_).all()
        assert (st_ >= -1e-12).all() and (st_ <= 1 + 1e-12).all(), mapping
        assert ((face >= 0) & (face < 6)).all()


@SETTINGS
@given(
    axes=st.tuples(*[st.sampled_from([-1.0, 0.0, 1.0])] * 3),
    eps=st.tuples(*[st.floats(-1e-7, 1e-7)] * 3),
)
@example(axes=(1.0, 1.0, 1.0), eps=(0.0, 0.0, 0.0))
@example(axes=(0.0, 1.0, 0.0), eps=(1e-300, 0.0, -1e-300))
@example(axes=(0.0, 0.0, 0.0), eps=(0.0, 0.0, 0.0))
def test_directions_within_1e7_of_every_seam(
    axes: tuple[float, ...], eps: tuple[float, ...]
) -> None:
    """Cube edges and corners (ties between |x|, |y|, |z|), the rim, the poles, the wrap:
    every lookup finite and inside its map; the zero vector falls back to −Z."""
    d = envmaps.unit(np.array([axes]) + np.array([eps]))
    assert np.isfinite(d).all() and math.isclose(float(np.linalg.norm(d)), 1.0)
    on_seams(d)


def hard_mesh() -> dict[str, Any]:
    """A row of small triangles, each vertex with one of the hard normals."""
    positions, normals, indices = [], [], []
    for k, n in enumerate(HARD_NORMALS):
        x = (k - len(HARD_NORMALS) / 2) * 0.15
        base = len(positions)
        positions += [[x, -0.05, 0], [x + 0.12, -0.05, 0], [x + 0.06, 0.08, 0]]
        normals += [n, n, n]
        indices.append([base, base + 1, base + 2])
    return {"positions": positions, "normals": normals, "indices": indices}


def doc(mapping: str, vector: str, stage: str, **over: Any) -> dict[str, Any]:
    textures: dict[str, Any] = {"t": {"builtin": "uv-grid", "size": 32}}
    name = "t"
    if mapping != "equirect":
        textures["m"] = {"convert": "t", "from": "equirect", "to": mapping, "size": 16}
        name = "m"
    scene = {
        "mesh": hard_mesh(),
        "camera": {"eye": [0.0, 0.0, 2.5], "target": [0, 0, 0]},
        "textures": textures,
        "layers": [
            {"effect": "environment", "texture": name, "mapping": mapping, "vector": vector}
        ],
        "output": {"width": 48, "height": 16, "formats": ["exr"], "texcoords": "npz"},
        "quality": {"msaa": 0, "texgen_stage": stage},
    }
    scene.update(over)
    return scene


def export_is_sane(scene_doc: dict[str, Any]) -> np.ndarray:
    """The export: finite unit directions, map coordinates inside the map; on the hard mesh,
    valid exactly where the normal is not zero. Returns frame 0's directions."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "c.npz"
        texcoords_only(parse_scene(scene_doc), out)
        data = np.load(out)
        d, m, valid = data["layer0"], data["layer0_map"], data["layer0_valid"]
    assert np.isfinite(d).all() and np.isfinite(m).all()
    assert np.allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-12)
    assert (m[..., :2] >= -1e-12).all() and (m[..., :2] <= 1 + 1e-12).all()
    if "normals" in scene_doc["mesh"]:
        zero = ~np.any(np.array(scene_doc["mesh"]["normals"]), axis=1)
        assert zero.any() and (valid[0] == ~zero).all()
    return np.asarray(d[0])


@pytest.mark.gl
@pytest.mark.parametrize("mapping", MAPPINGS)
@pytest.mark.parametrize("vector", ["reflection", "normal"])
@pytest.mark.parametrize("stage", ["vertex", "fragment"])
def test_hard_normals_render_finite(mapping: str, vector: str, stage: str) -> None:
    scene = doc(mapping, vector, stage)
    frame_is_finite(scene)
    export_is_sane(scene)


@pytest.mark.gl
@pytest.mark.parametrize(
    "model",
    [
        {"scale": [-1, 1, 1]},  # mirrored
        {"scale": [1.5, -0.5, -2], "rotate_deg": [30, 60, 0]},  # mirrored twice, then once
        {"scale": [1, 1, 0]},  # singular: flattened
        [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]],  # everything at one point
    ],
)
@pytest.mark.parametrize("mapping", MAPPINGS)
def test_mirrored_and_singular_models(model: Any, mapping: str) -> None:
    scene = doc(mapping, "reflection", "fragment", model=model)
    scene["mesh"] = {"builtin": "sphere", "subdivisions": 3}
    frame_is_finite(scene)
    export_is_sane(scene)


def test_mirroring_keeps_normals_outward() -> None:
    """A mirrored sphere reflects as the unmirrored one does, mirrored (normals keep facing
    out: the normal matrix carries det's sign)."""
    plain = doc("cube", "normal", "fragment")
    plain["mesh"] = {"builtin": "sphere", "subdivisions": 2}
    mirrored = {**plain, "model": {"scale": [-1, 1, 1]}}
    a, b = export_is_sane(plain), export_is_sane(mirrored)
    assert np.allclose(b, a * [-1, 1, 1], atol=1e-12)


@pytest.mark.gl
@pytest.mark.parametrize("mapping", MAPPINGS)
def test_eye_on_the_surface_and_huge_angles(mapping: str) -> None:
    """The camera on a vertex (its view vector is zero: the forward axis stands in), and
    rotate_y_deg = 1e300 (reduced modulo 360° exactly)."""
    scene = doc(mapping, "reflection", "vertex")
    scene["camera"] = {"eye": [0.0, -0.05, 0.0], "target": [0.0, 0.0, -1.0]}
    scene["layers"][0]["rotate_y_deg"] = 1e300
    frame_is_finite(scene)
    d = export_is_sane(scene)
    k = len(HARD_NORMALS) // 2  # the camera sits on this triangle's first vertex
    assert HARD_NORMALS[k] == [1, 0, 0]
    forward = envmaps.unit(np.array([0.0, 0.05, -1.0]))  # its view vector is zero
    want = envmaps.rotate_y(1e300) @ forward  # reflected in x = const: forward.x = 0
    assert np.allclose(d[3 * k], want, atol=1e-12)
