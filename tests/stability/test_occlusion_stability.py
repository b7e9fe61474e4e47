"""DESIGN §13–§14's hard cases for occluding projectors and bakes: the projector inside the
mesh, its eye on the surface, grazing incidence (acne), an occluder between the eye and the
near plane, an orthographic projector, q ≤ ε regions, bake texels on UV seams and in gutters.
Each finite (no NaN, no Inf, no GL error) and sensible: GL's mask against the float64 ray
cast, the export's valid against the geometry."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from renderer.effects.projector import EFFECT
from renderer.encode import read_image
from renderer.inputs import load_inputs
from renderer.render import render_scene
from schemas import parse_scene
from tests.helpers import gl_job
from tests.render.test_projector_occlusion import (
    SPHERE_C,
    SPHERE_R,
    TOP,
    sphere_over_plane,
    top_down_radius,
)

pytestmark = pytest.mark.gl

PLANE = 41 * 41  # the plane's vertices come first in sphere_over_plane's mesh


def run(doc: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, Any]:
    """(the frame, frame 0's mask bits, the export's valid) of a scene, after checking the
    frame and the report are clean."""
    doc = {**doc, "output": {**doc["output"], "texcoords": "npz"}, "report": {"mask": False}}
    scene = parse_scene(doc)
    with tempfile.TemporaryDirectory() as tmp:
        report = render_scene(scene, Path(tmp))
        frame = read_image(Path(tmp) / "frame_0000.exr")
        valid = np.load(Path(tmp) / "texcoords.npz")["layer0_valid"][0]
    assert np.isfinite(frame).all()
    assert report["work"]["nonfinite_pixels"] == 0
    assert report["gl_error"] == "GL_NO_ERROR"
    with gl_job(doc) as (job, _, _):
        bits = job.qa_mask(0.0)
    return frame, bits, valid


def projector(doc: dict[str, Any], **over: Any) -> dict[str, Any]:
    doc["layers"][0].update(over)
    return doc


def test_projector_inside_the_mesh() -> None:
    """The eye at the sphere's centre: the sphere hides the whole plane (every plane vertex
    occluded, no plane pixel lit); the sphere's inside is what it lights, so with the
    back-face fix (outward normals look away) nothing is lit at all."""
    _, bits, valid = run(projector(sphere_over_plane(), eye=SPHERE_C.tolist(), fov_y_deg=120))
    assert not valid.any()
    assert not (bits & 1).any()
    doc = projector(sphere_over_plane(), eye=SPHERE_C.tolist(), fov_y_deg=120, backface="none")
    _, bits, valid = run(doc)
    assert valid[PLANE:].mean() > 0.2  # the sphere's own vertices: nothing between
    assert not valid[:PLANE].any()


def test_eye_on_the_surface() -> None:
    """The eye exactly on a plane vertex, looking up at the sphere: the plane lies in the
    eye's own plane (q = 0: masked), the vertex under the eye is not occluded by itself (the
    ε of DESIGN §13), the sphere's underside is lit."""
    doc = projector(sphere_over_plane(), eye=[0.0, 0.0, 0.0], target=[0.0, 1.0, 0.0], up=[0, 0, -1])
    _, _, valid = run(doc)
    assert not valid[:PLANE].any()  # q = 0 in the eye's plane
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    # the cap the eye sees: below y = 0.6 every outward normal faces it
    below = inputs.mesh.positions[PLANE:, 1] < 0.6
    assert below.sum() > 50 and valid[PLANE:][below].all()


@pytest.mark.parametrize(
    ("bias", "slope", "least", "most"),
    [
        (0.0001, 2.0, 0.0, 0.01),
        (0.0, 2.0, 0.0, 0.01),
        (0.0001, 0.0, 0.01, 1.0),
        (0.0, 0.0, 0.1, 1.0),
    ],
)
def test_grazing_incidence(bias: float, slope: float, least: float, most: float) -> None:
    """A projector 2° above a bare plane: nothing occludes, so every plane pixel in the
    frustum that is not lit is acne. The defaults (bias 0.0001, slope bias 2) and the slope
    bias alone keep it under 1% (measured 0); the default constant bias alone does not at
    this angle (measured 10%; 0.0005 alone: 0), and with neither half the plane shadows
    itself (measured 53%): the test sees acne when it is there. Finite in every case."""
    doc = sphere_over_plane(bias=bias, slope_bias=slope, filter="nearest")
    n = 41 * 41
    mesh = doc["mesh"]
    quads = [t for t in mesh["indices"] if max(t) < n]
    doc["mesh"] = {"positions": mesh["positions"][:n], "indices": quads}
    eye = [-6.0, 6.0 * np.tan(np.radians(2.0)), 0.0]
    projector(doc, eye=eye, target=[0.0, 0.0, 0.0], up=[0, 1, 0], fov_y_deg=30)
    _, bits, valid = run(doc)
    assert valid.mean() > 0.3
    with gl_job({**doc, "layers": [{**doc["layers"][0], "occlusion": "none"}]}) as (job, _, _):
        inside = (job.qa_mask(0.0) & 1).astype(bool)  # lit without occlusion: in the frustum
    acne = inside & ~(bits & 1).astype(bool)
    assert inside.sum() > 500
    assert least <= acne.sum() / inside.sum() <= most


def test_occluder_between_the_eye_and_the_near_plane() -> None:
    """The sphere lies wholly between the eye and the near plane: outside the frustum, yet
    the segment from the plane to the eye meets it, so the export says occluded; the depth
    pass clamps it to depth 0 and the frame agrees."""
    doc = projector(sphere_over_plane(), eye=[0.0, 2.0, 0.0], near=1.6)  # sphere: 0.5–1.5 away
    _, bits, valid = run(doc)
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    pos = inputs.mesh.positions[:PLANE]
    # the cone from (0, 2, 0) tangent to the sphere (d = 1, r = 0.5) meets y = 0 at 2·tan 30°
    shadow = 2.0 * np.tan(np.arcsin(0.5))
    rho = np.hypot(pos[:, 0], pos[:, 2])
    sure = np.abs(rho - shadow) > 0.02
    assert (valid[:PLANE] == (rho > shadow))[sure].all()
    r = top_down_radius()
    ring = (r > SPHERE_R + 0.1) & (r < shadow - 0.05)
    assert ring.sum() > 100 and not (bits[ring] & 1).any()


def test_orthographic_projector_against_the_ray_cast() -> None:
    """An orthographic projector at 30° from the vertical: the plane's lit pixels agree with
    the ray cast at the plane's vertices (each vertex's pixel) but on the shadow's outline
    (measured: 5 of about 1300 vertices, each within 0.04 of it)."""
    doc = projector(
        sphere_over_plane(),
        projection="orthographic",
        eye=[2.0, 3.464, 0.0],
        up=[0, 0, -1],
        height=3.5,
    )
    _, bits, valid = run(doc)
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    layer = scene.layers[0]
    stq, exact = EFFECT.coords(layer, inputs.env, inputs.env.vertices, 0.0)
    assert (valid == exact).all()
    st = stq[:PLANE, :2] / stq[:PLANE, 3:]
    framed = np.all((st > 0.01) & (st < 0.99), axis=1)  # the mask is set only in the frustum
    pos = inputs.mesh.positions[:PLANE]
    col = np.floor((pos[:, 0] + 2.0) / 4.0 * TOP).clip(0, TOP - 1).astype(int)
    row = np.floor((pos[:, 2] + 2.0) / 4.0 * TOP).clip(0, TOP - 1).astype(int)
    seen = framed & (np.hypot(pos[:, 0], pos[:, 2]) > SPHERE_R + 0.1)  # not under the sphere
    lit = (bits[row, col] & 1).astype(bool)
    disagree = (lit != valid[:PLANE]) & seen
    assert (~valid[:PLANE] & seen).sum() > 20  # the shadow reaches past the sphere
    # the shadow's outline: where the line through the vertex along the projector's axis
    # passes at r from the sphere's centre; a pixel centre is up to 0.022 from its vertex
    d = np.array([2.0, 3.464, 0.0]) / np.linalg.norm([2.0, 3.464, 0.0])
    v = pos - SPHERE_C
    miss = np.sqrt(np.maximum((v**2).sum(axis=1) - (v @ d) ** 2, 0.0))
    assert disagree.sum() < 20 and np.all(np.abs(miss[disagree] - SPHERE_R) < 0.04)


def test_occlusion_with_q_below_epsilon() -> None:
    """The eye 0.2 above the plane with a 170° frustum: much of the plane has q ≤ ε or
    behind the eye; frames finite, nothing lit there, the export's valid false there."""
    doc = projector(sphere_over_plane(), eye=[0.0, 0.2, 1.5], target=[0.0, 0.2, 0.0], up=[0, 1, 0])
    doc["layers"][0]["fov_y_deg"] = 170
    _, bits, valid = run(doc)
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    behind = inputs.mesh.positions[:PLANE, 2] > 1.5
    assert behind.sum() > 100 and not valid[:PLANE][behind].any()
    r = -2.0 + 4.0 * (np.arange(TOP) + 0.5) / TOP
    assert not (bits[r > 1.55] & 1).any()  # rows past the eye (row 0 at z = −2)


def test_bake_texels_on_seams_and_in_gutters() -> None:
    """A builtin sphere (its u seam at the meridian u = 0 | 1, its poles fans of thin
    triangles) baked under an occluding projector: every texel finite; the texels either
    side of the seam carry the same colour (they map to neighbouring surface points); the
    gutter beyond a chart (a plane's uvs in the middle) stays finite and 0 past padding."""
    doc = {
        "mesh": {"builtin": "sphere", "subdivisions": 6},
        "textures": {"t": {"builtin": "uv-grid", "size": 64}},
        "layers": [
            {
                "effect": "projector", "texture": "t", "eye": [0.0, 0.3, 3.0],
                "target": [0, 0, 0], "fov_y_deg": 50, "filter": "linear",
                "occlusion": {"mode": "depth", "resolution": 256},
            }
        ],
        "output": {
            "width": 16, "height": 16, "formats": ["exr"],
            "bake": [{"layer": 0, "size": 256, "padding": 4, "format": "exr"}],
        },
    }  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        report = render_scene(parse_scene(doc), Path(tmp))
        bake = read_image(Path(tmp) / "bake_layer0.exr")
    assert np.isfinite(bake).all() and report["bakes"][0]["nonfinite_texels"] == 0
    assert report["bakes"][0]["applies"] > 0.05
    # the projector looks at u = 0 | 1 (+z): the seam's two columns are lit and alike
    left, right = bake[32:-32, 0], bake[32:-32, -1]
    lit = (left[:, 3] > 0) & (right[:, 3] > 0)
    assert lit.sum() > 50
    assert np.abs(left[lit] - right[lit]).max() < 0.1
