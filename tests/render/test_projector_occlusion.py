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
from testing import meshes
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


# -- a sphere over a plane: the shadow's analytic outline ------------------------------------

SPHERE_C, SPHERE_R, EYE_H = np.array([0.0, 1.0, 0.0]), 0.5, 4.0
# the cone from the eye (0, 4, 0) tangent to the sphere meets the plane y = 0 in a circle
SHADOW_R = EYE_H * np.tan(np.arcsin(SPHERE_R / (EYE_H - SPHERE_C[1])))
TOP = 128  # pixels of the top-down view of [-2, 2]²


def sphere_over_plane(**occlusion: Any) -> dict[str, Any]:
    mesh = meshes.sphere_over_plane(tuple(SPHERE_C), SPHERE_R)
    # looking straight down (-y), image up = -z, orthographic over [-2, 2]²
    view = [[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, -6], [0, 0, 0, 1]]
    proj = [[0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, -2 / 9.9, -10.1 / 9.9], [0, 0, 0, 1]]
    layer = {
        "effect": "projector",
        "texture": "t",
        "eye": [0.0, EYE_H, 0.0],
        "target": [0.0, 0.0, 0.0],
        "up": [0.0, 0.0, -1.0],
        "fov_y_deg": 80,
        "occlusion": {"mode": "depth", "resolution": 1024, **occlusion},
    }
    return {
        "mesh": mesh,
        "camera": {"view": view, "projection": proj},
        "textures": {"t": {"builtin": "checker", "size": 16}},
        "layers": [layer],
        "output": {"width": TOP, "height": TOP, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0},
    }


def top_down_radius() -> np.ndarray:
    """Each pixel centre's distance from the y axis, on the plane (row 0 at z = −2)."""
    c = -2.0 + 4.0 * (np.arange(TOP) + 0.5) / TOP
    x, z = np.meshgrid(c, c)
    return np.asarray(np.hypot(x, z))


@pytest.mark.parametrize(("filt", "resolution"), [("nearest", 256), ("pcf3", 1024), ("pcf5", 256)])
def test_sphere_shadow_on_the_plane_matches_its_analytic_outline(
    filt: str, resolution: int
) -> None:
    """Where the plane shows (outside the sphere's own disc seen from above), the layer
    applies exactly outside the shadow's circle of radius h · tan(asin(r / d)): every pixel
    that disagrees lies within 1 pixel of that circle (measured: none disagrees with a 1024²
    depth map; 12–16 pixels, all within 0.36 pixels of it, with 256²)."""
    with gl_job(sphere_over_plane(filter=filt, resolution=resolution)) as (job, _, _):
        bits = job.qa_mask(0.0)
    rho = top_down_radius()
    plane = rho > SPHERE_R + 2 * 4.0 / TOP  # the sphere hides ρ < r from above
    lit = (bits & 1).astype(bool)
    wrong = plane & (lit != (rho > SHADOW_R))
    px = 4.0 / TOP
    assert (plane & (rho < SHADOW_R)).sum() > 200  # the visible ring of shadow
    far = np.abs(rho - SHADOW_R) / px
    assert far[wrong].max(initial=0.0) < 1.0, far[wrong].max()
    # and without occlusion the ring is lit
    doc = sphere_over_plane()
    doc["layers"][0]["occlusion"] = "none"
    with gl_job(doc) as (job, _, _):
        open_bits = job.qa_mask(0.0)
    assert ((open_bits & 1).astype(bool) | ~plane).all()


def test_sphere_shadow_in_the_export_matches_its_analytic_outline() -> None:
    """The export's valid at the plane's vertices (a 0.1 grid): occluded exactly inside the
    shadow's circle (a vertex within 0.01 of it may go either way: the sphere is a
    polyhedron)."""
    scene = parse_scene(sphere_over_plane())
    inputs = load_inputs(scene)
    _, valid = EFFECT.coords(scene.layers[0], inputs.env, inputs.env.vertices, 0.0)
    n = 41 * 41
    pos = inputs.mesh.positions[:n]
    rho = np.hypot(pos[:, 0], pos[:, 2])
    sure = np.abs(rho - SHADOW_R) > 0.01
    assert (rho < SHADOW_R).sum() > 100
    assert (valid[:n] == (rho > SHADOW_R))[sure].all()


def test_several_projectors_each_keep_their_own_occlusion() -> None:
    """Three projectors over the sphere and plane: the first and third occlude (depth maps of
    their own sizes, on units of their own), the second does not. Each layer's mask bit
    shows its own shadow ring or none."""
    doc = sphere_over_plane()
    first = doc["layers"][0]
    second = {**first, "occlusion": "none"}
    third = {**first, "eye": [0.0, EYE_H, 0.0], "occlusion": {"mode": "depth", "resolution": 512}}
    doc["layers"] = [first, second, third]
    with gl_job(doc) as (job, _, _):
        assert sorted(job.depth_units) == [0, 2]
        assert len(set(job.depth_units.values())) == 2
        assert [u for u in job.uploaded if u.startswith("depth")] == ["depth0", "depth2"]
        bits = job.qa_mask(0.0)
    rho = top_down_radius()
    ring = (rho > SPHERE_R + 0.1) & (rho < SHADOW_R - 0.05)
    outside = rho > SHADOW_R + 0.05
    for layer, shadowed in ((0, True), (1, False), (2, True)):
        lit = ((bits >> layer) & 1).astype(bool)
        assert lit[outside].all()
        assert (not lit[ring].any()) if shadowed else lit[ring].all(), layer


@pytest.mark.assets
def test_two_projectors_on_the_bunny_against_the_reference(assets: Path) -> None:
    """An occluding projector and a plain one, mixed over each other, against the float64
    reference (ray-cast visibility for the first): under 3% of the covered pixels off."""
    doc = bunny(assets, {"mode": "depth", "resolution": 1024})
    plain = {**doc["layers"][0], "eye": [-1.5, 0.8, 1.5], "occlusion": "none"}
    doc["layers"].append({**plain, "combine": "mix", "strength": 0.5, "texture": "c"})
    doc["textures"]["c"] = {"builtin": "checker", "size": 32}
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    ref = render_reference(scene, inputs.env, 0.0, samples=1)
    cov = ref.coverage > 0.99
    got = gl_frame(doc)
    off = (np.abs(got[..., :3] - ref.image[..., :3]).max(axis=-1)[cov] > 0.05).mean()
    assert off < 0.03, off
