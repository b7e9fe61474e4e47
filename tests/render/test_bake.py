"""Bakes (DESIGN §14): a layer rendered into the mesh's UV space, its gutters filled; uvs
unwrapped with xatlas where the mesh has none."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from renderer import export
from renderer.bake import dilate
from renderer.encode import read_image
from renderer.inputs import load_inputs
from renderer.render import render_scene
from renderer.sampling import sample_level
from schemas import parse_scene

pytestmark = pytest.mark.gl


def sphere_projector(**extra: Any) -> dict[str, Any]:
    layer = {
        "effect": "projector",
        "texture": "t",
        "eye": [0.4, 0.5, 3.0],
        "target": [0, 0, 0],
        "fov_y_deg": 30,
        "filter": "linear",
        "strength": 0.75,
    }
    return {
        "mesh": {"builtin": "sphere", "subdivisions": 12},
        "textures": {"t": {"builtin": "spot", "size": 64}},
        "layers": [{**layer, **extra}],
        "output": {
            "width": 32,
            "height": 32,
            "formats": [],
            "bake": [{"layer": 0, "size": 512, "format": "exr"}],
        },
    }


def bake_at(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """The bake (top row first, as written) sampled bilinearly at uvs (t up)."""
    return sample_level(image[::-1].astype(np.float64), uv, True, "clamp", np.zeros(4))


def vertex_error(tmp_path: Path, size: int) -> np.ndarray:
    """Per lit vertex: |the bake at its uv − the texture at its exported (s/q, t/q) ×
    strength| (max over RGBA)."""
    doc = sphere_projector()
    doc["output"]["bake"][0]["size"] = size
    scene = parse_scene(doc)
    report = render_scene(scene, tmp_path / str(size))
    image = read_image(tmp_path / str(size) / "bake_layer0.exr")
    assert image.shape == (size, size, 4)
    assert report["bakes"][0]["nonfinite_texels"] == 0
    inputs = load_inputs(scene)
    coords = export.compute(list(scene.layers), inputs.env, [0.0], "f64")[0]
    stq, valid = coords.coords[0], coords.valid[0]
    st = stq[:, :2] / np.where(valid, stq[:, 3], 1.0)[:, None]
    inside = valid & np.all((st > 0.02) & (st < 0.98), axis=1)
    assert inside.sum() > 100
    tex = inputs.textures["t"].pixels.astype(np.float64)
    want = sample_level(tex, st[inside], True, "clamp", np.zeros(4))
    want[:, :3] *= 0.75
    got = bake_at(image, inputs.mesh.uvs[inside])
    return np.asarray(np.abs(got - want).max(axis=1))


def test_bake_matches_the_texture_at_each_vertex(tmp_path: Path) -> None:
    """At each vertex the bake, sampled at its uv, is the texture at the vertex's exported
    (s/q, t/q) × strength (alpha 1) wherever it is lit; the difference is the bake's
    discretisation (the spot texture is piecewise bilinear: kinks at its texel edges), so
    it halves when the bake's side doubles. Measured (99th percentile, max): 256² 0.026,
    0.037; 512² 0.013, 0.019; 1024² 0.0065, 0.0095; 2048² 0.0032, 0.0047."""
    coarse, fine = vertex_error(tmp_path, 256), vertex_error(tmp_path, 512)
    assert float(np.percentile(fine, 99)) < 0.02, np.percentile(fine, [50, 99, 100])
    assert float(fine.max()) < 0.03
    assert float(np.percentile(fine, 99)) < 0.6 * float(np.percentile(coarse, 99))


def test_a_view_dependent_layer_is_baked_from_frame_0s_camera(tmp_path: Path) -> None:
    """A sphere map (view-dependent) on a turntable: the bake is frame 0's view — at each
    vertex it is the texture at the vertex's exported frame-0 (s, t) — and not frame 2's
    (measured: 99th percentile 0.0024, max 0.013; frame 2's: 90th percentile 0.99)."""
    doc = sphere_projector()
    doc["layers"] = [{"effect": "sphere_map", "texture": "t", "filter": "linear"}]
    doc["camera"] = {"eye": [0.5, 0.8, 3.0], "target": [0, 0, 0], "orbit": {"frames": 4}}
    scene = parse_scene(doc)
    render_scene(scene, tmp_path)
    image = read_image(tmp_path / "bake_layer0.exr")
    inputs = load_inputs(scene)
    tex = inputs.textures["t"].pixels.astype(np.float64)
    got = bake_at(image, inputs.mesh.uvs)

    def error(frame: int) -> np.ndarray:
        env = inputs.env_at(frame)
        coords = export.compute(list(scene.layers), env, [0.0], "f64")[0]
        st, valid = coords.coords[0], coords.valid[0]
        want = sample_level(tex, st, True, "clamp", np.zeros(4))
        return np.asarray(np.abs(got - want).max(axis=1)[valid])

    first = error(0)
    assert float(np.percentile(first, 99)) < 0.01 and float(first.max()) < 0.03
    assert float(np.percentile(error(2), 90)) > 0.5  # the camera has turned 180°


def test_bake_alpha_where_the_layer_applies(tmp_path: Path) -> None:
    """Alpha (an opaque texture's 1) where the layer applies, 0 where it does not (the far
    side, outside the frustum), as the export's valid says at the vertices; RGB 0 wherever
    alpha is 0 (the bake holds the layer alone, nothing behind it)."""
    doc = sphere_projector()
    doc["textures"]["t"] = {"builtin": "checker", "size": 64}
    scene = parse_scene(doc)
    render_scene(scene, tmp_path)
    image = read_image(tmp_path / "bake_layer0.exr")
    alpha = image[..., 3]
    # 1 inside; between only in the frustum's last half texel, where bilinear filtering
    # blends the texture with the (transparent) border colour
    assert alpha.min() == 0.0 and alpha.max() == 1.0
    assert ((alpha > 0) & (alpha < 1)).mean() < 0.01
    assert 0.02 < (alpha > 0).mean() < 0.5
    assert np.all(image[alpha == 0, :3] == 0.0)
    inputs = load_inputs(scene)
    coords = export.compute(list(scene.layers), inputs.env, [0.0], "f64")[0]
    stq, valid = coords.coords[0], coords.valid[0]
    st = stq[:, :2] / np.where(valid, stq[:, 3], 1.0)[:, None]
    inner = valid & np.all((st > 0.05) & (st < 0.95), axis=1)
    at = bake_at(image, inputs.mesh.uvs)[:, 3]
    assert inner.sum() > 100 and (~valid).sum() > 1000
    assert np.all(at[inner] > 0.99)
    # away from the frustum's rim (where a vertex's neighbour texels straddle it): 0
    outside = ~valid & np.all(np.abs(st - 0.5) > 0.6, axis=1)
    assert outside.sum() > 500 and np.all(at[outside] == 0.0)


def test_occluded_texels_are_not_baked(tmp_path: Path) -> None:
    """A sphere under a projector without the back-face fix: with occlusion its near half
    hides its far half, so the far half's texels are not baked (alpha 0); without, the
    projection shines through onto the far half too."""
    doc = sphere_projector(eye=[0.0, 0.0, 3.0], fov_y_deg=60, occlusion={"mode": "depth"})
    doc["layers"][0]["backface"] = "none"  # only the depth pass keeps the far side dark
    doc["textures"]["t"] = {"builtin": "checker", "size": 8}
    render_scene(parse_scene(doc), tmp_path / "occ")
    occ = read_image(tmp_path / "occ" / "bake_layer0.exr")[..., 3] > 0
    del doc["layers"][0]["occlusion"]
    render_scene(parse_scene(doc), tmp_path / "open")
    open_ = read_image(tmp_path / "open" / "bake_layer0.exr")[..., 3] > 0
    # without occlusion the projection shines through onto the far half as well
    assert open_.mean() > 1.6 * occ.mean()
    assert not np.any(occ & ~open_)


def test_dilate_fills_gutters_from_the_nearest_covered_texel() -> None:
    covered = np.zeros((16, 16), dtype=bool)
    covered[4:8, 4:8] = True
    color = np.zeros((16, 16, 4), dtype=np.float32)
    color[4:8, 4:8] = [1, 0, 0, 1]
    color[4:8, 7] = [0, 1, 0, 1]
    out = dilate(color, covered, 2)
    assert np.all(out[4:8, 9] == [0, 1, 0, 1])  # two texels right of the green column
    assert np.all(out[2, 4] == [1, 0, 0, 1])  # two texels above the red block
    assert np.all(out[4:8, 10] == 0) and np.all(out[1, 4] == 0)  # three away: left alone
    assert np.all(out[covered] == color[covered])  # covered texels keep their own value
    assert dilate(color, covered, 0) is color


def test_gutters_and_uv_seams(tmp_path: Path) -> None:
    """A plane whose uvs fill the middle of the bake: texels within ``padding`` of it carry
    the chart's edge colour, farther ones are 0; every texel finite."""
    n = 4
    pos = [[x, 0.0, z] for z in np.linspace(-1, 1, n) for x in np.linspace(-1, 1, n)]
    uvs = [[0.25 + 0.5 * (x + 1) / 2, 0.25 + 0.5 * (1 - z) / 2] for x, _, z in pos]
    tris = []
    for r in range(n - 1):
        for c in range(n - 1):
            a = r * n + c
            tris += [[a, a + n, a + 1], [a + 1, a + n, a + n + 1]]
    doc = {
        "mesh": {"positions": pos, "uvs": uvs, "indices": tris},
        "textures": {"t": {"builtin": "uv-grid", "size": 32}},
        "layers": [{"effect": "matrix", "texture": "t", "filter": "linear"}],
        "output": {
            "width": 16, "height": 16, "formats": [],
            "bake": [{"layer": 0, "size": 64, "padding": 3, "format": "exr"}],
        },
    }  # fmt: skip
    render_scene(parse_scene(doc), tmp_path)
    image = read_image(tmp_path / "bake_layer0.exr")
    alpha = image[..., 3]
    assert np.isfinite(image).all()
    assert np.all(alpha[16:48, 16:48] == 1.0)  # the chart
    # + 3 texels of gutter along each side (Euclidean: the corners are rounded off)
    assert np.all(alpha[13:51, 16:48] == 1.0) and np.all(alpha[16:48, 13:51] == 1.0)
    assert alpha[13, 13] == 0.0 and alpha[14, 14] == 1.0  # 3√2 > 3, 2√2 ≤ 3
    assert np.all(alpha[:13] == 0.0) and np.all(alpha[51:] == 0.0)
    assert np.all(alpha[:, :13] == 0.0) and np.all(alpha[:, 51:] == 0.0)
    assert np.allclose(image[14, 16:48], image[16, 16:48])  # the edge row, copied outwards


def test_a_bake_uploads_what_its_layer_reads(tmp_path: Path) -> None:
    """Only what is called for: a matrix layer on the mesh's uvs is baked from its uvs
    alone (no positions, no normals); a projector's from positions, normals (its back-face
    fix) and the uvs that place its triangles; a projector with occlusion adds its depth map."""
    doc = sphere_projector()
    doc["layers"].append({"effect": "matrix", "texture": "t", "scroll_per_s": [0.1, 0]})
    doc["output"]["bake"] = [{"layer": 1, "size": 32}, {"layer": 0, "size": 32}]
    report = render_scene(parse_scene(doc), tmp_path / "a")
    uploads = {b["layer"]: b["attributes_uploaded"] for b in report["bakes"]}
    assert uploads == {1: ["uv"], 0: ["position", "normal", "uv"]}
    doc["layers"][0]["occlusion"] = {"mode": "depth", "resolution": 64}
    report = render_scene(parse_scene(doc), tmp_path / "b")
    assert report["bakes"][1]["attributes_uploaded"] == ["position", "normal", "uv", "depth0"]


def test_generated_uvs_go_to_every_export(tmp_path: Path) -> None:
    """An inline mesh without uvs, ``uvs: generate``: xatlas's uvs in [0, 1]², vertices split
    along the seams (positions copied), the npz carries uvs and indices, and the bake of a
    projector agrees with the export at its vertices as on a mesh with its own uvs."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=3)
    doc = sphere_projector()
    doc["mesh"] = {
        "positions": ico.vertices.tolist(),
        "indices": ico.faces.tolist(),
        "uvs": "generate",
    }
    doc["output"]["bake"] = [{"layer": 0, "size": 512, "format": "exr", "padding": 4}]
    scene = parse_scene(doc)
    render_scene(scene, tmp_path)
    npz = np.load(tmp_path / "texcoords.npz")
    uvs, idx, pos = npz["uvs"], npz["indices"], npz["positions"]
    assert len(pos) > len(ico.vertices) and len(uvs) == len(pos)
    assert uvs.min() >= 0.0 and uvs.max() <= 1.0
    assert idx.shape == ico.faces.shape and idx.max() < len(pos)
    # each vertex is one of the mesh's: the same sphere
    assert np.allclose(np.linalg.norm(pos, axis=1), 1.0)
    image = read_image(tmp_path / "bake_layer0.exr")
    inputs = load_inputs(scene)
    stq, valid = npz["layer0"][0], npz["layer0_valid"][0]
    st = stq[:, :2] / np.where(valid, stq[:, 3], 1.0)[:, None]
    inside = valid & np.all((st > 0.02) & (st < 0.98), axis=1)
    tex = inputs.textures["t"].pixels.astype(np.float64)
    want = sample_level(tex, st[inside], True, "clamp", np.zeros(4))
    want[:, :3] *= 0.75
    got = bake_at(image, uvs[inside])
    err = np.abs(got - want).max(axis=1)
    assert inside.sum() > 50
    # a vertex on a chart's rim is sampled half inside its chart, half in the dilated
    # gutter (the nearest texel's colour), and the atlas spends fewer texels on the sphere
    # than the builtin's uvs: measured 99th percentile 0.027, max 0.046 (0.013 and 0.019
    # with the builtin's own uvs at this size)
    assert float(np.percentile(err, 90)) < 0.01, np.percentile(err, [50, 90, 99, 100])
    assert float(np.percentile(err, 99)) < 0.04 and float(err.max()) < 0.07


def test_bake_needs_uvs() -> None:
    from schemas import SceneError

    doc = sphere_projector()
    doc["mesh"] = {"positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}
    with pytest.raises(SceneError) as info:
        parse_scene(doc)
    assert info.value.errors[0].pointer == "/mesh/uvs"
