"""Projectors with occlusion (a depth pass), falloff and soft edges (DESIGN §13), against the
float64 reference (ray-cast visibility)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from renderer.effects.projector import EFFECT, occluded
from renderer.inputs import load_inputs
from renderer.reference import psnr, render_reference
from schemas import parse_scene
from tests.conftest import asset_mesh
from tests.helpers import gl_frame, gl_job

pytestmark = pytest.mark.gl


def plane_scene(**layer: Any) -> dict[str, Any]:
    return {
        "mesh": {"builtin": "plane", "subdivisions": 8},
        "camera": {"eye": [0, 2.5, 2.5], "target": [0, 0, 0]},
        "textures": {"t": {"builtin": "uv-grid", "size": 64}},
        "layers": [
            {
                "effect": "projector",
                "texture": "t",
                "eye": [0.3, 2.0, 1.0],
                "target": [0, 0, 0],
                "fov_y_deg": 50,
                "height": 1.5,
                "filter": "linear",
                "combine": "replace",
                "border_color": [0.2, 0.1, 0.0, 1.0],
                **layer,
            }
        ],
        "output": {"width": 64, "height": 64, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0, "texgen_stage": "fragment"},
    }


@pytest.mark.parametrize(
    "layer",
    [
        {"falloff": {"mode": "linear", "range": 4.0}},
        {"falloff": {"mode": "inverse_square", "range": 2.5}, "projection": "orthographic"},
        {"edge_softness": 0.3},
        {"falloff": {"mode": "linear", "range": 3.0}, "edge_softness": 0.5},
    ],
)
def test_falloff_and_soft_edges_match_the_reference(layer: dict[str, Any]) -> None:
    """GL against float64, per-fragment texgen: ≥ 60 dB (measured 88–93), and the knob
    changes the frame."""
    doc = plane_scene(**layer)
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    got = gl_frame(doc)
    ref = render_reference(scene, inputs.env, 0.0, samples=1)
    cov = ref.coverage > 0.99
    rmse = float(np.sqrt(((got[..., :3] - ref.image[..., :3])[cov] ** 2).mean()))
    assert psnr(rmse) >= 60.0
    plain = gl_frame(plane_scene())
    assert (np.abs(plain - got).max(axis=-1) > 0.02).sum() > 100


def bunny(assets: Path, occlusion: Any) -> dict[str, Any]:
    return {
        "mesh": asset_mesh(assets, "stanford-bunny"),
        "model": {"scale": [11, 11, 11], "translate": [0.2, -1.1, 0]},
        "camera": {"eye": [0.0, 0.4, 2.6], "target": [0, 0, 0], "fov_y_deg": 40},
        "textures": {"t": {"builtin": "uv-grid", "size": 256}},
        "layers": [
            {
                "effect": "projector",
                "texture": "t",
                "eye": [1.2, 1.6, 1.8],
                "target": [0, 0, 0],
                "fov_y_deg": 30,
                "backface": "none",
                "occlusion": occlusion,
                "combine": "replace",
                "border_color": [0.1, 0.1, 0.1, 1],
            }
        ],
        "output": {"width": 128, "height": 128, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0},
    }


@pytest.mark.assets
@pytest.mark.parametrize("filt", ["nearest", "pcf3", "pcf5"])
def test_bunny_self_occlusion_against_ray_casting(assets: Path, filt: str) -> None:
    """The depth pass against float64 ray casting: under 3% of the covered pixels differ by
    more than 0.05 (shadow edges; measured 1.3–1.8% at 192²), where without occlusion the
    image shines through the ear onto the body (over 5% differ; measured 8.2% at 128²)."""
    occ = {"mode": "depth", "resolution": 1024, "filter": filt}
    doc = bunny(assets, occ)
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    ref = render_reference(scene, inputs.env, 0.0, samples=1)
    cov = ref.coverage > 0.99

    def off(frame: np.ndarray) -> float:
        return float((np.abs(frame[..., :3] - ref.image[..., :3]).max(axis=-1)[cov] > 0.05).mean())

    assert off(gl_frame(doc)) < 0.03
    assert off(gl_frame(bunny(assets, "none"))) > 0.05


@pytest.mark.assets
def test_export_masks_occluded_vertices(assets: Path) -> None:
    """The export's valid is the ray cast's: a vertex behind the mesh from the projector is
    not valid; without occlusion every vertex in front of it is."""
    with_occ = parse_scene(bunny(assets, {"mode": "depth"}))
    inputs = load_inputs(with_occ)
    layer = with_occ.layers[0]
    _, valid = EFFECT.coords(layer, inputs.env, inputs.env.vertices, 0.0)
    hidden = occluded(layer, inputs.env, inputs.env.centred)
    assert 0.2 < hidden.mean() < 0.9
    assert (valid == ~hidden).all()
    plain = parse_scene(bunny(assets, "none"))
    _, all_valid = EFFECT.coords(plain.layers[0], inputs.env, inputs.env.vertices, 0.0)
    assert all_valid.all()


def test_no_depth_pass_without_occlusion() -> None:
    """Only what is called for: a depth pass (and its texture) exists only for a layer that
    asks for occlusion."""
    with gl_job(plane_scene()) as (job, _, _):
        assert job.depth_units == {} and not any(u.startswith("depth") for u in job.uploaded)
    with gl_job(plane_scene(occlusion={"mode": "depth", "resolution": 64})) as (job, _, _):
        assert list(job.depth_units) == [0] and "depth0" in job.uploaded
