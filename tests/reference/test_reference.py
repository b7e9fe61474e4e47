"""The reference renderer proved on cases with a known answer, then used to prove the knobs.

GL gives the reference only its visibility buffer; these cases are built so the exact image is
known without it: a quad whose pixel centres land on texel centres, and a plane under a tilted
projector whose (s, t) per pixel is worked out here from the projector's pose alone.
"""

from __future__ import annotations

import base64
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from renderer.encode import write_exr
from renderer.inputs import load_inputs
from renderer.reference import render_reference
from schemas import parse_scene
from tests.helpers import gl_frame

pytestmark = pytest.mark.gl

IDENTITY = [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
N = 32  # output and texture side


def quad(z: float = 0.0) -> dict[str, Any]:
    """The NDC square [-1, 1]² (camera = identity), uvs from 0 to 1, normals +z."""
    return {
        "positions": [[-1, -1, z], [1, -1, z], [1, 1, z], [-1, 1, z]],
        "normals": [[0, 0, 1]] * 4,
        "uvs": [[0, 0], [1, 0], [1, 1], [0, 1]],
        "indices": [[0, 1, 2], [0, 2, 3]],
    }


def ramp_texture(side: int) -> dict[str, Any]:
    """Linear EXR whose bilinear value at (s, t) is (s, t, 0, 1) exactly, for s and t in
    [0.5/side, 1 − 0.5/side]: texel i holds (i + 0.5) / side."""
    c = (np.arange(side) + 0.5) / side
    s, t = np.meshgrid(c, c)
    img = np.stack([s, t, np.zeros_like(s), np.ones_like(s)], axis=-1)[::-1]  # top row first
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ramp.exr"
        write_exr(path, img.astype(np.float32), pixel_type="float")
        return {"data": base64.b64encode(path.read_bytes()).decode(), "linear": True}


def scene_doc(layer: dict[str, Any], texture: dict[str, Any], **over: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "mesh": quad(),
        "camera": {"view": IDENTITY, "projection": IDENTITY},
        "textures": {"t": texture},
        "layers": [layer],
        "output": {"width": N, "height": N, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0},
    }
    doc.update(over)
    return doc


def reference(doc: dict[str, Any], samples: int = 1) -> np.ndarray:
    scene = parse_scene(doc)
    return render_reference(scene, load_inputs(scene).env, 0.0, samples=samples).image


@pytest.mark.parametrize("filt", ["nearest", "linear"])
def test_textured_quad_reproduces_the_texture_exactly(filt: str) -> None:
    layer = {"effect": "matrix", "texture": "t", "filter": filt, "address": "edge"}
    doc = scene_doc(layer, {"builtin": "uv-grid", "size": N, "linear": True})
    tex = load_inputs(parse_scene(doc)).textures["t"].pixels.astype(np.float64)
    want = tex[::-1]  # texture row 0 is the bottom; images are top row first
    for samples in (1, 4) if filt == "nearest" else (1,):
        got = reference(doc, samples)
        np.testing.assert_allclose(got, want, atol=1e-12)
    gl = gl_frame(doc)  # GL samples a half-float copy of the texture
    np.testing.assert_allclose(gl, want, atol=2e-3)


def projected_st(x: np.ndarray, y: np.ndarray, eye: list[float], fov_y_deg: float) -> np.ndarray:
    """(s, t) of the points (x, y, 0) under a projector at ``eye`` aimed at the origin (up +y,
    aspect 1), from its pose alone."""
    e = np.array(eye, dtype=np.float64)
    f = -e / np.linalg.norm(e)
    r = np.cross(f, [0.0, 1.0, 0.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.stack([x, y, np.zeros_like(x)], axis=-1) - e
    depth = d @ f
    k = math.tan(math.radians(fov_y_deg) / 2)
    return np.stack([0.5 + 0.5 * (d @ r) / (depth * k), 0.5 + 0.5 * (d @ u) / (depth * k)], -1)


PROJECTOR = {
    "effect": "projector",
    "texture": "t",
    "eye": [1.5, 0.5, 2.0],
    "target": [0, 0, 0],
    "up": [0, 1, 0],
    "fov_y_deg": 110,
    "aspect": 1,
    "backface": "none",
    "filter": "linear",
    "address": "edge",
}


def pixel_centres() -> tuple[np.ndarray, np.ndarray]:
    c = (np.arange(N) + 0.5) / N * 2 - 1
    x, y = np.meshgrid(c, c[::-1])  # top row first
    return x, y


def test_projector_on_a_plane_matches_the_pose_exactly() -> None:
    doc = scene_doc(PROJECTOR, ramp_texture(64))
    want = projected_st(*pixel_centres(), PROJECTOR["eye"], PROJECTOR["fov_y_deg"])  # type: ignore[arg-type]
    inside = ((want > 0.5 / 64) & (want < 1 - 0.5 / 64)).all(axis=-1)
    assert inside.mean() > 0.9
    got = reference(doc)
    np.testing.assert_allclose(got[..., :2][inside], want[inside], atol=1e-9)


def test_vertex_divide_shows_the_affine_artifact_fragment_divide_does_not() -> None:
    doc = scene_doc(PROJECTOR, ramp_texture(64))
    want = projected_st(*pixel_centres(), PROJECTOR["eye"], PROJECTOR["fov_y_deg"])  # type: ignore[arg-type]
    inside = ((want > 0.5 / 64) & (want < 1 - 0.5 / 64)).all(axis=-1)
    fragment = gl_frame(doc)[..., :2]
    vertex = gl_frame({**doc, "quality": {"msaa": 0, "projective_divide": "vertex"}})[..., :2]
    err_f = np.abs(fragment - want)[inside].max()
    err_v = np.abs(vertex - want)[inside].max()
    assert err_f < 1e-4  # float32; the ramp is exact in half floats
    assert err_v > 0.02  # (s/q, t/q) interpolated across the two triangles: visibly wrong


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(((a - b) ** 2).mean()))


def test_fragment_stage_sphere_map_is_closer_to_the_reference_on_a_coarse_mesh() -> None:
    doc = {
        "mesh": {"builtin": "sphere", "subdivisions": 2},
        "textures": {"t": {"builtin": "uv-grid", "size": 128}},
        "layers": [{"effect": "sphere_map", "texture": "t", "filter": "linear"}],
        "output": {"width": 64, "height": 64, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 4},
    }
    ref = reference(doc, samples=4)
    vertex = rmse(gl_frame(doc), ref)
    fragment = rmse(gl_frame({**doc, "quality": {"msaa": 4, "texgen_stage": "fragment"}}), ref)
    assert fragment < 0.75 * vertex, (fragment, vertex)


@pytest.mark.parametrize("effect", ["matrix", "projector", "sphere_map"])
def test_stages_agree_where_the_math_is_linear_or_the_mesh_fine(effect: str) -> None:
    layer: dict[str, Any] = {"effect": effect, "texture": "t", "filter": "linear"}
    if effect == "projector":
        layer.update(eye=[1, 2, 3], target=[0, 0, 0], backface="normal")
    doc = {
        "mesh": {"builtin": "sphere", "subdivisions": 24},
        "textures": {"t": {"builtin": "checker", "size": 64}},
        "layers": [layer],
        "output": {"width": 48, "height": 48, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0},
    }
    vertex = gl_frame(doc)
    fragment = gl_frame({**doc, "quality": {"msaa": 0, "texgen_stage": "fragment"}})
    assert np.abs(vertex - fragment).mean() < 0.01


def test_supersample_is_the_box_filter_of_the_bigger_render() -> None:
    doc = scene_doc(
        {"effect": "matrix", "texture": "t", "filter": "nearest", "rotate_deg": 30},
        {"builtin": "checker", "size": 16},
        mesh={"builtin": "sphere", "subdivisions": 6},
        camera={"eye": [0, 0, 3], "target": [0, 0, 0]},
    )
    big = gl_frame({**doc, "output": {**doc["output"], "width": 2 * N, "height": 2 * N}})
    box = big.reshape(N, 2, N, 2, 4).mean(axis=(1, 3))
    small = gl_frame({**doc, "quality": {"msaa": 0, "supersample": 2}})
    np.testing.assert_allclose(small, box, atol=1e-6)


def test_filter_override_equals_the_layers_own_setting() -> None:
    layer = {"effect": "matrix", "texture": "t", "rotate_deg": 20, "scale": [3, 3]}
    doc = scene_doc(
        layer,
        {"builtin": "checker", "size": 64},
        mesh={"builtin": "sphere", "subdivisions": 8},
        camera={"eye": [0, 0, 3], "target": [0, 0, 0]},
    )
    override = gl_frame({**doc, "quality": {"msaa": 0, "filter": "nearest"}})
    own = gl_frame({**doc, "layers": [{**layer, "filter": "nearest"}]})
    np.testing.assert_array_equal(override, own)
    assert np.abs(override - gl_frame(doc)).max() > 0.1  # and it did change the image


def test_per_pixel_coordinates_fragment_stage_exact_vertex_stage_off() -> None:
    from renderer.reference import reference_coords
    from tests.helpers import gl_job

    doc = {
        "mesh": {"builtin": "sphere", "subdivisions": 2},
        "textures": {"t": {"builtin": "uv-grid", "size": 128}},
        "layers": [{"effect": "sphere_map", "texture": "t"}],
        "output": {"width": 64, "height": 64},
    }
    errors = {}
    for stage in ("vertex", "fragment"):
        with gl_job({**doc, "quality": {"msaa": 0, "texgen_stage": stage}}) as (job, inp, sc):
            st, gl_ids = job.probe(0.0, 0)
            ref, ref_ids, _ = reference_coords(sc, inp.env, 0.0, 0)
        keep = (gl_ids == ref_ids) & (ref_ids >= 0)
        assert keep.sum() > 500
        errors[stage] = np.linalg.norm((st - ref) * 128, axis=-1)[keep]
    assert errors["fragment"].max() < 0.01  # texels: float32 only
    assert errors["vertex"].mean() > 0.5  # interpolating (s, t) across coarse triangles


def test_strided_reference_is_the_full_reference_subsampled() -> None:
    doc = {
        "mesh": {"builtin": "torus", "subdivisions": 4},
        "textures": {"t": {"builtin": "checker", "size": 64}},
        "layers": [{"effect": "matrix", "texture": "t", "filter": "trilinear"}],
        "output": {"width": 40, "height": 30},
    }
    scene = parse_scene(doc)
    env = load_inputs(scene).env
    full = render_reference(scene, env, 0.0, samples=2).image
    part = render_reference(scene, env, 0.0, samples=2, stride=3).image
    np.testing.assert_allclose(part, full[::3, ::3], atol=1e-12)


def test_job_accuracy_report_small_and_strided(tmp_path: Path) -> None:
    from renderer.render import render_scene
    from renderer.report import accuracy_stride

    layer = {"effect": "matrix", "texture": "t", "filter": "nearest", "address": "edge"}
    doc = scene_doc(layer, {"builtin": "uv-grid", "size": N, "linear": True})
    doc["report"] = {"accuracy": True, "accuracy_samples": 2}
    report = render_scene(parse_scene(doc), tmp_path / "a")
    acc = report["accuracy"]
    assert acc["stride"] == 1 and acc["pixels_compared"] == N * N
    assert acc["frames"][0]["rmse"] < 1e-3  # the texel-exact quad: half floats only
    assert report["timings_ms"]["accuracy"] > 0
    big = {**doc, "output": {"width": 600, "height": 500, "formats": ["exr"], "texcoords": "none"}}
    big["frames"] = {"count": 20, "fps": 10}
    big["layers"] = [{**layer, "scroll_per_s": [0.01, 0]}]
    report = render_scene(parse_scene(big), tmp_path / "b")
    acc = report["accuracy"]
    assert acc["stride"] == accuracy_stride(600, 500, 2) == 2
    assert accuracy_stride(600, 500) == 3 and accuracy_stride(600, 500, 8) == 5
    assert [f["frame"] for f in acc["frames"]] == [0, 3, 5, 8, 11, 14, 16, 19]
    assert all(np.isfinite(f["rmse"]) for f in acc["frames"])
    assert render_scene(parse_scene({**doc, "report": {}}), tmp_path / "c")["accuracy"] is None
