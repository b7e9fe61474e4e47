"""Orientation, hard cases (DESIGN §8), only what is called for, GL hygiene."""

from __future__ import annotations

import base64
import io
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer import export
from renderer.encode import read_image
from renderer.gl.programs import Signature, assemble
from renderer.inputs import load_inputs
from renderer.render import render_scene
from schemas import parse_scene
from tests.helpers import gl_job

pytestmark = pytest.mark.gl

PLANE = {"builtin": "plane", "subdivisions": 4}


def png_b64(rgb: np.ndarray) -> str:
    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="PNG")
    return base64.b64encode(buf.getvalue()).decode()


def asymmetric(n: int = 64) -> np.ndarray:
    """Top-left quadrant red, top-right green, bottom-left blue, bottom-right white (as seen
    in an image viewer: row 0 is the top)."""
    img = np.zeros((n, n, 3), np.uint8)
    h = n // 2
    img[:h, :h] = (255, 0, 0)
    img[:h, h:] = (0, 255, 0)
    img[h:, :h] = (0, 0, 255)
    img[h:, h:] = (255, 255, 255)
    return img


def test_projected_image_is_upright_from_the_projector(tmp_path: Path) -> None:
    # The camera sits at the projector, with its frustum: the frame must show the image.
    eye = [0.0, 0.0, 2.0]
    doc = {
        "mesh": PLANE,
        "camera": {"eye": eye, "target": [0, 0, 0], "fov_y_deg": 30},
        "textures": {"img": {"data": png_b64(asymmetric())}},
        "layers": [
            {
                "effect": "projector",
                "texture": "img",
                "eye": eye,
                "target": [0, 0, 0],
                "fov_y_deg": 30,
                "combine": "replace",
            }
        ],
        "output": {"width": 64, "height": 64, "texcoords": "none"},
        "quality": "draft",
    }
    render_scene(parse_scene(doc), tmp_path)
    got = np.asarray(Image.open(tmp_path / "frame_0000.png"))[..., :3].astype(int)
    for (r, c), colour in {
        (16, 16): (255, 0, 0),
        (16, 48): (0, 255, 0),
        (48, 16): (0, 0, 255),
        (48, 48): (255, 255, 255),
    }.items():
        assert np.abs(got[r, c] - colour).max() < 40, (r, c, got[r, c])


def test_uv_grid_is_upright_on_a_plane(tmp_path: Path) -> None:
    # uv (0, 0) is the image's bottom-left: the uv-grid's white marker is at the top-left.
    doc = {
        "mesh": PLANE,
        "camera": {"eye": [0, 0, 2.42], "target": [0, 0, 0], "fov_y_deg": 45},
        "textures": {"g": {"builtin": "uv-grid", "size": 64}},
        "layers": [{"effect": "matrix", "texture": "g", "filter": "nearest"}],
        "output": {"width": 64, "height": 64, "texcoords": "none"},
        "quality": "draft",
    }
    render_scene(parse_scene(doc), tmp_path)
    got = np.asarray(Image.open(tmp_path / "frame_0000.png"))[..., :3].astype(int)
    assert got[10, 10].min() > 240  # the marker, top-left
    assert got[54, 54, 0] > 150 and got[54, 54, 1] < 120  # bottom-right: s high, t low (red)


HARD: dict[str, dict[str, Any]] = {
    # vertices at q = 0 and q < 0: the projector sits inside the mesh's plane span
    "q_zero_and_negative": {
        "mesh": {
            "positions": [[-1, -1, 0], [1, -1, 0], [0, 1, 0], [0, 0, 2], [1, 1, 3]],
            "indices": [[0, 1, 2], [2, 3, 4], [0, 3, 4]],
        },
        "layers": [
            {
                "effect": "projector",
                "texture": "t",
                "eye": [0, 0, 2],
                "target": [0, 0, 0],
                "backface": "none",
            }
        ],
    },
    "straddling_triangle": {
        "mesh": {"positions": [[-1, 0, -1], [1, 0, -1], [0, 0, 4]], "indices": [[0, 1, 2]]},
        "layers": [
            {
                "effect": "projector",
                "texture": "t",
                "eye": [0, 0.5, 1],
                "target": [0, 0, 0],
                "backface": "none",
                "fov_y_deg": 170,
            }
        ],
    },
    "sphere_map_r_minus_z": {
        "mesh": {
            "positions": [[0, 0, 0], [1e-9, 0, 0], [0, 1e-9, 0]],
            "normals": [[1, 0, 0], [0, 1, 0], [0, 0, 0]],
        },
        "layers": [{"effect": "sphere_map", "texture": "t", "mode": "reflection"}],
    },
    "zero_and_non_unit_normals": {
        "mesh": {
            "positions": [[-1, -1, 0], [1, -1, 0], [0, 1, 0], [1, 1, 0]],
            "normals": [[0, 0, 0], [0, 0, 50], [0, 1e-30, 0], [3, 0, 4]],
            "indices": [[0, 1, 2], [1, 3, 2]],
        },
        "layers": [
            {"effect": "sphere_map", "texture": "t", "mode": "normal"},
            {"effect": "projector", "texture": "t", "eye": [0, 0, 2], "target": [0, 0, 0]},
        ],
    },
    "singular_model": {
        "mesh": {"builtin": "sphere", "subdivisions": 2},
        "model": {"scale": [1, 0, 1]},
        "layers": [
            {"effect": "sphere_map", "texture": "t"},
            {"effect": "projector", "texture": "t", "eye": [0, 3, 0.1], "target": [0, 0, 0]},
        ],
    },
    "non_uniform_scale": {
        "mesh": {"builtin": "torus", "subdivisions": 2},
        "model": {"scale": [3, 0.01, 1e-6]},
        "layers": [
            {"effect": "sphere_map", "texture": "t"},
            {"effect": "matrix", "texture": "t", "source": "normal_eye"},
        ],
    },
    "near_zero_far_huge": {
        "mesh": {"builtin": "sphere", "subdivisions": 2},
        "camera": {"eye": [0, 0, 3], "target": [0, 0, 0], "near": 1e-9, "far": 1e30},
        "layers": [
            {
                "effect": "projector",
                "texture": "t",
                "eye": [0, 0, 3],
                "target": [0, 0, 0],
                "near": 1e-9,
                "far": 1e30,
                "depth_clip": True,
            }
        ],
    },
    "fov_tiny_and_huge": {
        "mesh": {"builtin": "sphere", "subdivisions": 2},
        "camera": {"eye": [0, 0, 3], "target": [0, 0, 0], "fov_y_deg": 179.999},
        "layers": [
            {
                "effect": "projector",
                "texture": "t",
                "eye": [0, 0, 3],
                "target": [0, 0, 0],
                "fov_y_deg": 1e-6,
            },
            {
                "effect": "projector",
                "texture": "t",
                "eye": [0, 3, 0],
                "target": [0, 0, 0],
                "up": [0, 0, 1],
                "fov_y_deg": 179.999,
            },
        ],
    },
    "scroll_1e6_seconds": {
        "mesh": {"builtin": "sphere", "subdivisions": 2},
        "layers": [
            {
                "effect": "matrix",
                "texture": "t",
                "scroll_per_s": [0.1234567, 0.3],
                "rotate_deg_per_s": 33.3,
            }
        ],
        "frames": {"times": [1e6, 1e6 + 0.5]},
    },
    "far_from_origin": {
        "mesh": {"builtin": "sphere", "subdivisions": 2},
        "model": {"translate": [1e6, 1e6, -1e6]},
        "camera": {"eye": [1e6, 1e6, -1e6 + 3], "target": [1e6, 1e6, -1e6]},
        "layers": [
            {"effect": "sphere_map", "texture": "t"},
            {
                "effect": "projector",
                "texture": "t",
                "eye": [1e6 + 1, 1e6 + 2, -1e6 + 3],
                "target": [1e6, 1e6, -1e6],
            },
        ],
    },
    "degenerate_and_duplicate_triangles": {
        "mesh": {
            "positions": [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]],
            "indices": [[0, 1, 2], [0, 1, 3], [0, 1, 3], [3, 3, 3]],
        },
        "layers": [
            {"effect": "sphere_map", "texture": "t"},
            {"effect": "projector", "texture": "t", "eye": [0, 0, 2], "target": [0, 0, 0]},
        ],
    },
}


@pytest.mark.parametrize("case", sorted(HARD))
def test_hard_case_is_finite(case: str, tmp_path: Path) -> None:
    doc = {
        "textures": {"t": {"builtin": "uv-grid", "size": 32}},
        "output": {"width": 48, "height": 48, "formats": ["png", "exr"], "exr_type": "float"},
    } | HARD[case]
    scene = parse_scene(doc)
    report = render_scene(scene, tmp_path)
    assert report["work"]["nonfinite_pixels"] == 0
    assert report["gl_error"] == "GL_NO_ERROR"
    for k in range(report["frames"]["requested"]):
        assert np.isfinite(read_image(tmp_path / f"frame_{k:04d}.exr")).all()
    data = np.load(tmp_path / "texcoords.npz")
    for name in data.files:
        if data[name].dtype.kind == "f":
            assert np.isfinite(data[name]).all(), name


def test_hard_case_masks() -> None:
    scene = parse_scene({"textures": {"t": {"builtin": "checker"}}} | HARD["q_zero_and_negative"])
    inputs = load_inputs(scene)
    (lc,) = export.compute(list(scene.layers), inputs.env, [0.0], "f64")
    q = lc.coords[0, :, 3]
    np.testing.assert_array_equal(lc.valid[0], q > 1e-6)
    assert (q <= 0).any() and (q > 0).any()
    scene = parse_scene(
        {"textures": {"t": {"builtin": "checker"}}} | HARD["zero_and_non_unit_normals"]
    )
    inputs = load_inputs(scene)
    sphere, proj = export.compute(list(scene.layers), inputs.env, [0.0], "f64")
    assert list(sphere.valid[0]) == [False, True, True, True]  # the zero normal only
    np.testing.assert_allclose(sphere.coords[0, 3], [0.5 + 0.5 * 0.6, 0.5])  # (3,0,4) → unit
    assert not proj.valid[0, 0]


def test_huge_time_keeps_precision() -> None:
    """At t = 1e6 s the coordinates are reduced modulo the period (not 1e5), and two frames
    0.5 s apart differ by exactly Δt × scroll modulo 1 at every vertex: the scroll keeps
    float64's precision (float32 time or offset would be off by ~1e-2 there)."""
    case = HARD["scroll_1e6_seconds"]
    scene = parse_scene({"textures": {"t": {"builtin": "checker"}}} | case)
    inputs = load_inputs(scene)
    (lc,) = export.compute(list(scene.layers), inputs.env, scene.times(), "f64")
    assert np.abs(lc.coords).max() < 4  # reduced modulo the period, not 1e5
    scroll_only = {**case["layers"][0], "rotate_deg_per_s": 0.0}  # a pure translation
    scene = parse_scene(
        {"textures": {"t": {"builtin": "checker"}}} | case | {"layers": [scroll_only]}
    )
    (t0, t1) = scene.times()
    (lc,) = export.compute(list(scene.layers), load_inputs(scene).env, [t0, t1], "f64")
    step = lc.coords[1] - lc.coords[0] - (t1 - t0) * np.array(scroll_only["scroll_per_s"])
    step -= np.round(step)  # equal modulo 1
    assert np.abs(step).max() <= 1e-9, np.abs(step).max()


# -- only what the scene calls for -------------------------------------------------------


def test_scroll_only_program_holds_no_other_effect() -> None:
    scene = parse_scene(
        {
            "mesh": PLANE,
            "textures": {"t": {"builtin": "checker"}},
            "layers": [{"effect": "matrix", "texture": "t", "scroll_per_s": [1, 0]}],
        }
    )
    vert, frag = assemble(Signature.of(list(scene.layers)))
    for source in (vert, frag):
        for word in (
            "u_texture_matrix0",
            "v_stq",
            "u_normal_eye0",
            "u_modelview0",
            "in_normal",
            "Projective",
            "Sphere",
            "combine_add",
            "combine_mix",
        ):
            assert word not in source
    assert "in_uv" in vert and "u_coord_matrix0" in vert


def test_no_normal_reading_layer_uploads_no_normals() -> None:
    doc = {
        "mesh": PLANE,
        "textures": {"t": {"builtin": "checker"}},
        "layers": [
            {"effect": "matrix", "texture": "t"},
            {
                "effect": "projector",
                "texture": "t",
                "eye": [0, 0, 2],
                "target": [0, 0, 0],
                "backface": "none",
            },
        ],
        "output": {"width": 8, "height": 8},
    }
    with gl_job(doc) as (job, _, _scene):
        assert job.uploaded == ["position", "uv"]
    doc["layers"][1]["backface"] = "normal"
    with gl_job(doc) as (job, _, _scene):
        assert job.uploaded == ["position", "normal", "uv"]


def test_static_scene_with_ten_times_renders_once(tmp_path: Path) -> None:
    doc = {
        "mesh": PLANE,
        "textures": {"t": {"builtin": "checker"}, "unused": {"builtin": "spot"}},
        "layers": [{"effect": "matrix", "texture": "t"}],
        "frames": {"times": [i / 10 for i in range(10)]},
        "output": {"width": 16, "height": 16},
    }
    report = render_scene(parse_scene(doc), tmp_path)
    assert report["work"]["frames_rendered"] == 1 and report["work"]["frames_reused"] == 9
    assert report["work"]["textures_loaded"] == ["t"]
    assert len(list(tmp_path.glob("frame_*.png"))) == 10
    data = np.load(tmp_path / "texcoords.npz")
    assert data["layer0"].shape[0] == 1 and data["times"].shape == (10,)


def test_animated_scene_renders_every_frame_and_caches_program(tmp_path: Path) -> None:
    doc = {
        "mesh": PLANE,
        "textures": {"t": {"builtin": "checker"}},
        "layers": [{"effect": "matrix", "texture": "t", "scroll_per_s": [0.3, 0]}],
        "frames": {"count": 3, "fps": 2},
        "output": {"width": 16, "height": 16},
    }
    first = render_scene(parse_scene(doc), tmp_path / "a")
    second = render_scene(parse_scene(doc), tmp_path / "b")
    assert first["work"]["frames_rendered"] == 3
    # one job asks the cache once per program: compiled or hit, never both. The forward
    # program, and a re-shaded job's corner and shading pass
    w = first["work"]
    programs = 1 + (2 if w["frames_reshaded"] else 0)
    assert w["programs_compiled"] + w["program_cache_hits"] == programs
    assert second["work"]["programs_compiled"] == 0 and second["work"]["program_cache_hits"] >= 1
    frames = [np.asarray(Image.open(tmp_path / "a" / f"frame_{k:04d}.png")) for k in range(3)]
    assert not np.array_equal(frames[0], frames[1])
    data = np.load(tmp_path / "a" / "texcoords.npz")
    assert data["layer0"].shape == (3, 25, 2)
    np.testing.assert_allclose(data["layer0"][1] - data["layer0"][0], [[0.15, 0]] * 25)


def test_job_releases_its_gl_objects() -> None:
    doc = {
        "mesh": PLANE,
        "textures": {"t": {"builtin": "checker"}},
        "layers": [{"effect": "matrix", "texture": "t", "address": "mirror"}],
        "output": {"width": 8, "height": 8},
    }
    with gl_job(doc) as (job, _, _scene):
        job.draw(0.0)
        job.read()
        job.qa_mask(0.0)
        held = list(job.objects)
        assert held
    assert job.objects == []
    assert all(type(obj.mglo).__name__ == "InvalidObject" for obj in held)


def test_texcoords_json_layout(tmp_path: Path) -> None:
    doc = {
        "mesh": PLANE,
        "textures": {"t": {"builtin": "checker"}},
        "layers": [{"effect": "projector", "texture": "t", "eye": [0, 0, 2], "target": [0, 0, 0]}],
        "output": {"width": 8, "height": 8, "texcoords": "json"},
    }
    render_scene(parse_scene(doc), tmp_path)
    import json

    data = json.loads((tmp_path / "texcoords.json").read_text())
    assert data["times"] == [0.0] and len(data["positions"]) == 25
    (layer,) = data["layers"]
    assert layer["components"] == ["s", "t", "r", "q"] and len(layer["coords"][0][0]) == 4
    assert all(layer["valid"][0])
