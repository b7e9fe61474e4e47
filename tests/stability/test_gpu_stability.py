"""DESIGN §8 on the GPU: Hypothesis-generated scenes around each singularity, rendered; the
frames are read back (EXR) and must hold no NaN or Inf, and the per-vertex coordinates the
vertex stage computed (transform feedback) must match float64 within the stated bound.

Bound (float32, u = 2⁻²⁴), as in tests/render/test_gpu_vs_numpy.py: 16·u·Σ|K_ij·x_j| for a
coordinate that is a dot product of a matrix row and a homogeneous input. For normals the
direction error after a normal matrix N is ~3·u·cond(N) rad; it is asserted where that is
below 1e-3 (cond ≤ 1e4) and only finiteness and unit length above (at cond = 1e12 float32 has
no correct digits left, and Texgen does not pretend otherwise: it stays finite and unit).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from renderer import export, texgen
from renderer.constants import EPS_Q
from renderer.effects.matrix import matrix_k, matrix_source
from renderer.effects.projector import projector_matrices
from renderer.encode import read_image
from renderer.inputs import load_inputs
from renderer.render import render_scene
from schemas import parse_scene
from tests.helpers import gl_job

pytestmark = pytest.mark.gl
U32 = 2.0**-24
GPU = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)


def grid(n: int, half: float, z: float = 0.0, offset: tuple[float, float, float] = (0, 0, 0)):
    """An n × n vertex grid in the x-y plane (normals +z, uvs 0..1), two triangles a cell."""
    c = np.linspace(-half, half, n)
    x, y = np.meshgrid(c, c)
    pos = np.stack([x.ravel(), y.ravel(), np.full(n * n, z)], -1) + np.array(offset)
    uv = np.stack([(x.ravel() + half) / (2 * half), (y.ravel() + half) / (2 * half)], -1)
    idx = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            idx += [[a, a + 1, a + n + 1], [a, a + n + 1, a + n]]
    return {
        "positions": pos.tolist(),
        "normals": [[0.0, 0.0, 1.0]] * (n * n),
        "uvs": uv.tolist(),
        "indices": idx,
    }


def frame_is_finite(doc: dict[str, Any]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        report = render_scene(parse_scene(doc), Path(tmp))
        img = read_image(Path(tmp) / "frame_0000.exr")
    assert np.isfinite(img).all()
    assert report["work"]["nonfinite_pixels"] == 0
    assert report["gl_error"] == "GL_NO_ERROR"


def base(mesh: dict[str, Any], layer: dict[str, Any], **over: Any) -> dict[str, Any]:
    doc = {
        "mesh": mesh,
        "textures": {"t": {"builtin": "checker", "size": 32}},
        "layers": [layer],
        "camera": {"eye": [0.0, -3.0, 2.5], "target": [0, 0, 0], "up": [0, 0, 1]},
        "output": {"width": 32, "height": 32, "formats": ["exr"], "texcoords": "npz"},
        "quality": {"msaa": 0},
    }
    doc.update(over)
    return doc


@GPU
@given(delta=st.floats(1e-9, 1e-7), side=st.sampled_from([-1.0, 1.0]))
@example(delta=1e-9, side=1.0)
def test_vertices_within_1e7_of_the_projector_plane(delta: float, side: float) -> None:
    """A projector in the plane of the grid, looking along +x: its q = 0 plane is x = 0, and
    grid columns sit at x = ±delta. Frames stay finite; q matches float64 within its bound,
    and where float64's q clears EPS_Q by more than that bound the GPU's validity is the
    float64 export's: valid above, not valid below (the GPU's own test, q > EPS_Q, read back
    per vertex from the per-vertex-divide program, whose ``ok`` is that test's result)."""
    mesh = grid(5, 1.0)
    for v in mesh["positions"]:
        if abs(v[0]) < 1e-12:
            v[0] = side * delta
    layer = {
        "effect": "projector",
        "texture": "t",
        "eye": [0.0, 0.0, 0.0],
        "target": [1.0, 0.0, 0.0],
        "up": [0, 0, 1],
        "fov_y_deg": 90,
        "backface": "none",
    }
    doc = base(mesh, layer)
    frame_is_finite(doc)
    with gl_job(doc) as (job, inputs, scene):
        got = job.capture(0.0)["v_stq0"].astype(np.float64)
        texmat, _, _ = projector_matrices(scene.layers[0], inputs.env)
        (coords,) = export.compute(list(scene.layers), inputs.env, [0.0], "f64")
    x = texgen.homogeneous(inputs.env.centred)
    want = x @ texmat.T
    bound = 16 * U32 * (np.abs(x) @ np.abs(texmat).T) + 1e-12
    assert np.isfinite(got).all()
    assert (np.abs(got - want) <= bound).all()
    valid64 = coords.valid[0]
    clear = np.abs(want[:, 3] - EPS_Q) > bound[:, 3]  # float32 cannot flip the decision
    assert valid64[clear].any() and not valid64[clear].all()  # both sides are tested
    divide = base(mesh, layer, quality={"msaa": 0, "projective_divide": "vertex"})
    with gl_job(divide) as (job, _, _):
        ok = job.capture(0.0)["v_ok0"][:, 0] > 0.5
    np.testing.assert_array_equal(ok[clear], valid64[clear])


@GPU
@given(eps=st.floats(-1e-7, 1e-7), phi=st.floats(0, 2 * math.pi))
@example(eps=0.0, phi=0.0)
def test_normals_within_1e7_of_grazing_sphere_map(eps: float, phi: float) -> None:
    """Normals perpendicular to the view (± eps): r → (0, 0, −1), m → 0, the rim fallback.
    The GPU's (s, t) stay finite and inside the map's disc (within float32 rounding)."""
    mesh = grid(4, 0.5, z=0.0)
    d = np.array([math.cos(phi), math.sin(phi), 0.0])
    mesh["normals"] = [list(d * math.cos(eps) + np.array([0, 0, math.sin(eps)]))] * 16
    layer = {"effect": "sphere_map", "texture": "t", "mode": "reflection"}
    doc = base(mesh, layer, camera={"eye": [0, 0, 3], "target": [0, 0, 0]})
    frame_is_finite(doc)
    with gl_job(doc) as (job, _, _):
        out = job.capture(0.0)
    st_ = out["v_st0"].astype(np.float64)
    assert np.isfinite(st_).all()
    assert (np.linalg.norm(st_ - 0.5, axis=1) <= 0.5 + 1e-6).all()


@GPU
@given(log_cond=st.floats(0.0, 12.0), yaw=st.floats(0, 360))
@example(log_cond=12.0, yaw=0.0)
def test_model_matrices_with_condition_up_to_1e12(log_cond: float, yaw: float) -> None:
    c = 10.0**log_cond
    model = {"translate": [0, 0, 0], "rotate_deg": [20.0, yaw, 0.0], "scale": [1, c**-0.5, 1 / c]}
    layer = {"effect": "sphere_map", "texture": "t", "mode": "normal"}
    doc = base({"builtin": "sphere", "subdivisions": 3}, layer, model=model)
    frame_is_finite(doc)
    with gl_job(doc) as (job, inputs, scene):
        got = job.capture(0.0)["v_st0"].astype(np.float64)
        from renderer.effects.sphere_map import EFFECT as SPHERE_MAP

        want, _ = SPHERE_MAP.coords(scene.layers[0], inputs.env, inputs.env.vertices, 0.0)
    assert np.isfinite(got).all()
    n_gpu = (got - 0.5) * 2  # the normal form: (s, t) = 0.5 + 0.5 n_xy
    assert (np.linalg.norm(n_gpu, axis=1) <= 1 + 1e-5).all()
    if 3 * U32 * c <= 1e-3:
        assert np.abs(got - want).max() <= 3 * U32 * c + 1e-5


@GPU
@given(t=st.floats(0.0, 1e7), speed=st.floats(-5.0, 5.0))
@example(t=1e7, speed=0.123)
def test_scroll_times_up_to_1e7_seconds_on_the_gpu(t: float, speed: float) -> None:
    layer = {"effect": "matrix", "texture": "t", "scroll_per_s": [speed, -speed / 3]}
    doc = base(grid(4, 1.0), layer, frames={"times": [t]})
    frame_is_finite(doc)
    with gl_job(doc) as (job, inputs, scene):
        got = job.capture(t)["v_st0"].astype(np.float64)
        lay = scene.layers[0]
        k = matrix_k(lay, inputs.env, t)
        x = matrix_source(lay, inputs.env)
    want = x @ k.T
    assert (np.abs(got - want) <= 16 * U32 * (np.abs(x) @ np.abs(k).T) + 1e-6).all()


@GPU
@given(offset=st.floats(-1e7, 1e7), yaw=st.floats(0, 360))
@example(offset=1e7, yaw=45.0)
def test_meshes_1e7_from_the_origin(offset: float, yaw: float) -> None:
    """Positions are centred in float64 before the float32 upload, and the offset is folded
    into the float64 matrices: a grid 1e7 away projects as precisely as one at the origin.
    The GPU's (s, t, r, q) of the far grid are compared with float64's of the same grid, the
    projector and the camera moved with it, at the origin: within float32's bound there
    (plus 1e-8 for float64's rounding of the 1e7 offsets that cancel)."""

    def doc_at(o: float) -> dict[str, Any]:
        mesh = grid(4, 1.0, offset=(o, o / 2, 0.0))
        layer = {
            "effect": "projector",
            "texture": "t",
            "eye": [o + 0.5, o / 2 + 0.3, 3.0],
            "target": [o, o / 2, 0.0],
            "fov_y_deg": 60,
            "backface": "normal",
        }
        camera = {"eye": [o, o / 2 - 3.0, 2.5], "target": [o, o / 2, 0.0], "up": [0, 0, 1]}
        return base(mesh, layer, camera=camera, model={"rotate_deg": [0, 0, 0]})

    doc = doc_at(offset)
    frame_is_finite(doc)
    with gl_job(doc) as (job, _, _):
        got = job.capture(0.0)["v_stq0"].astype(np.float64)
    scene = parse_scene(doc_at(0.0))
    inputs = load_inputs(scene)
    texmat, _, _ = projector_matrices(scene.layers[0], inputs.env)
    x = texgen.homogeneous(inputs.env.centred)
    want = x @ texmat.T  # the grid at the origin, in float64
    assert (np.abs(got - want) <= 16 * U32 * (np.abs(x) @ np.abs(texmat).T) + 1e-8).all()
    q = want[:, 3]
    assert (q > 0).all()
    st_ = want[:, :2] / q[:, None]
    assert ((st_ > -0.5) & (st_ < 1.5)).all()  # the grid is in view of the projector


@GPU
@given(
    scale=st.floats(1e6, 3e38),
    source=st.sampled_from(["uv", "position_object", "normal_eye"]),
    filt=st.sampled_from(["nearest", "linear", "trilinear"]),
)
@example(scale=8.1e37, source="uv", filt="linear")  # found by tests/render/test_valid_scenes
def test_texture_coordinates_up_to_float32s_largest(scale: float, source: str, filt: str) -> None:
    """A matrix layer may scale its coordinates up to float32's largest value: past 2^24,
    where float32 holds no fraction, they saturate (``COORD_MAX``) — times the texture's
    size in the sampler they would be infinite, and llvmpipe samples NaN there."""
    layer = {"effect": "matrix", "texture": "t", "source": source, "scale": [scale, 1.0]}
    frame_is_finite(base(grid(4, 1.0), {**layer, "filter": filt}))


@GPU
@given(reach=st.floats(1e3, 1e150), mode=st.sampled_from(["inverse_square", "linear"]))
@example(reach=4.3e148, mode="inverse_square")  # found by tests/render/test_valid_scenes
def test_falloff_ranges_up_to_the_schemas_largest(reach: float, mode: str) -> None:
    """A falloff range may be 1e150 (``Depth``): its square is infinite in float32 past 1.8e19,
    and inf / inf would be a NaN pixel; the factor is a ratio in [0, 1] first."""
    layer = {
        "effect": "projector", "texture": "t", "eye": [0.3, -0.2, 3.0], "target": [0, 0, 0],
        "fov_y_deg": 60, "falloff": {"mode": mode, "range": reach},
    }  # fmt: skip
    frame_is_finite({**base(grid(4, 1.0), layer), "quality": {"msaa": 4}})
