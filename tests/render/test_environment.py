"""The environment layer on the GPU (DESIGN §12): directions per vertex against float64, frames
against the float64 reference, the three mappings of one panorama against each other, and no
seam at the equirect wrap, a cube edge or the paraboloid rim."""

from __future__ import annotations

import base64
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from renderer import envmaps
from renderer.encode import write_exr
from renderer.inputs import load_inputs
from renderer.reference import psnr, reference_coords, render_reference
from renderer.sampling import mip_chain, sample
from schemas import parse_scene
from tests.conftest import asset_mesh, asset_texture
from tests.helpers import gl_frame, gl_job

pytestmark = pytest.mark.gl
U32 = 2.0**-24
MAPPINGS = ["equirect", "cube", "dual_paraboloid"]


def exr_data(img: np.ndarray) -> dict[str, Any]:
    """An inline linear EXR texture of ``img`` (rows as the file stores them: top first)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.exr"
        write_exr(path, img.astype(np.float32), pixel_type="float")
        return {"data": base64.b64encode(path.read_bytes()).decode(), "linear": True}


def pattern(d: np.ndarray) -> np.ndarray:
    """An environment continuous in the direction, with detail a wrong mip level shows: a
    3D sine checker (red/green) over a vertical ramp (blue)."""
    v = 0.5 + 0.45 * np.sin(9 * d[..., 0]) * np.sin(9 * d[..., 1] + 1) * np.sin(9 * d[..., 2] + 2)
    return np.stack([v, 1 - v, 0.5 + 0.4 * d[..., 1], np.ones_like(v)], axis=-1)


def env_textures(mapping: str, size: int, f: Any = pattern) -> dict[str, Any]:
    """The environment ``f`` as the texture ``env`` of ``mapping``: an equirect or
    paraboloid map made in float64 by ``envmaps``, or a cube map of six face images."""
    shape = envmaps.layout_shape(mapping, size)
    _, h, w = shape
    gy, gx = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
    if mapping == "cube":
        textures: dict[str, Any] = {}
        for k, name in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
            # a face file's top row is t = 0
            textures[f"face_{name}"] = exr_data(f(envmaps.cube_dir(k, gx / w, gy / h)))
        textures["env"] = {
            "cube_faces": {n: f"face_{n}" for n in ("px", "nx", "py", "ny", "pz", "nz")}
        }
        return textures
    img = f(envmaps.texel_dirs(mapping, shape, gx, gy))
    return {"env": exr_data(img[::-1])}  # texels are bottom row first, files top first


def pano_scene(assets: Path, mapping: str, **layer: Any) -> dict[str, Any]:
    textures: dict[str, Any] = {"pano": asset_texture(assets, "field.jpg")}
    name = "pano"
    if mapping != "equirect":
        textures["env"] = {"convert": "pano", "from": "equirect", "to": mapping, "size": 192}
        name = "env"
    return {
        "mesh": asset_mesh(assets, "teapot"),
        "model": {"rotate_deg": [15, 40, 0], "scale": [0.7, 0.7, 0.7]},
        "camera": {"eye": [0.4, 1.2, 3.4], "target": [0, 0, 0]},
        "textures": textures,
        "layers": [
            {
                "effect": "environment",
                "texture": name,
                "mapping": mapping,
                "combine": "replace",
                "rotate_y_deg": 75,
                **layer,
            }
        ],
        "output": {"width": 64, "height": 64, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0, "texgen_stage": "fragment"},
    }


def expected_directions(inputs: Any, scene: Any) -> np.ndarray:
    """d_env per vertex from DESIGN §12 as written, from the scene's own fields."""
    m = scene.model
    from renderer import transforms as tf

    model = tf.trs(m.translate, m.rotate_deg, m.scale)
    p = inputs.mesh.positions @ model[:3, :3].T + model[:3, 3]
    n = inputs.mesh.normals @ np.linalg.inv(model[:3, :3])  # (M⁻¹)ᵀ applied to rows
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    i = p - np.array(scene.camera.eye)
    i /= np.linalg.norm(i, axis=1, keepdims=True)
    layer = scene.layers[0]
    d = i - 2 * n * np.einsum("ij,ij->i", n, i)[:, None] if layer.vector == "reflection" else n
    a = -math.radians(layer.rotate_y_deg)
    rot = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    return np.asarray(d @ rot.T)


@pytest.mark.assets
@pytest.mark.parametrize("vector", ["reflection", "normal"])
def test_directions_per_vertex(assets: Path, vector: str) -> None:
    """The export's d_env and map coordinates against the formula on an odd pose (rotated,
    non-uniformly scaled and mirrored model), and the vertex stage's (transform feedback)
    within float32's bound."""
    doc = pano_scene(assets, "cube", vector=vector)
    doc["model"] = {
        "rotate_deg": [25, -70, 10],
        "scale": [1.3, -0.6, 0.9],
        "translate": [0.2, 0, -0.4],
    }
    doc["quality"] = {"msaa": 0, "texgen_stage": "vertex"}
    with gl_job(doc) as (job, inputs, scene):
        want = expected_directions(inputs, scene)
        from renderer.effects.environment import EFFECT

        coords, valid = EFFECT.coords(scene.layers[0], inputs.env, inputs.env.vertices, 0.0)
        assert valid.all()
        assert np.abs(coords[:, :3] - want).max() < 1e-12
        st, face = envmaps.lookup("cube", want)
        assert np.abs(coords[:, 3:5] - st).max() < 1e-9 and (coords[:, 5] == face).all()
        got = job.capture(0.0)["v_dir0"].astype(np.float64)
        # float32: matrices, positions and normals rounded, a normalisation, a reflection
        assert np.abs(got - want).max() < 64 * U32 * 8


@pytest.mark.assets
@pytest.mark.parametrize("mapping", MAPPINGS)
@pytest.mark.parametrize("vector", ["reflection", "normal"])
@pytest.mark.parametrize(("filt", "floor_db"), [("linear", 50.0), ("trilinear", 33.0)])
def test_frames_match_the_reference(
    assets: Path, mapping: str, vector: str, filt: str, floor_db: float
) -> None:
    """GL against the float64 reference, per-fragment texgen, over fully covered pixels:
    bilinear ≥ 50 dB (measured 60–95), trilinear ≥ 33 dB (measured 35–56: GL's level of
    detail comes from 2 × 2 quads, the reference's from one pixel's step)."""
    doc = pano_scene(assets, mapping, vector=vector, filter=filt)
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    got = gl_frame(doc)
    ref = render_reference(scene, inputs.env, 0.0, samples=1)
    cov = ref.coverage > 0.99
    rmse = float(np.sqrt(((got[..., :3] - ref.image[..., :3])[cov] ** 2).mean()))
    assert cov.sum() > 800
    assert psnr(rmse) >= floor_db, psnr(rmse)


@pytest.mark.assets
def test_the_mappings_of_one_panorama_render_alike(assets: Path) -> None:
    """field.jpg looked up directly and converted to a 192² cube and a 2·192 × 192
    paraboloid map: the three frames within 30 dB of each other (measured 33.7 and 34.3)."""
    frames = {m: gl_frame(pano_scene(assets, m, filter="trilinear")) for m in MAPPINGS}
    cov = frames["equirect"][..., 3] > 0.99
    for m in ("cube", "dual_paraboloid"):
        rmse = float(np.sqrt(((frames[m] - frames["equirect"])[..., :3][cov] ** 2).mean()))
        assert psnr(rmse) >= 30.0, (m, psnr(rmse))


# a camera that puts each mapping's seam in the middle of the frame of a sphere showing its
# normals' directions: the wrap (+Z), a cube corner (1, 1, 1), the paraboloid rim (+X)
SEAM_VIEW = {
    "equirect": [0.07, 0.4, 3.0],
    "cube": [1.8, 1.7, 1.9],
    "dual_paraboloid": [3.0, 0.5, 0.06],
}


def seam_scene(mapping: str, filt: str = "trilinear", f: Any = pattern) -> dict[str, Any]:
    return {
        "mesh": {"builtin": "sphere", "subdivisions": 5},
        "camera": {"eye": SEAM_VIEW[mapping], "target": [0, 0, 0]},
        "textures": env_textures(mapping, 32, f),
        "layers": [
            {
                "effect": "environment",
                "texture": "env",
                "mapping": mapping,
                "vector": "normal",
                "filter": filt,
                "combine": "replace",
            }
        ],
        "output": {"width": 64, "height": 64, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0, "texgen_stage": "fragment"},
    }


def interior(coverage: np.ndarray, band: int = 2) -> np.ndarray:
    """Covered pixels at least ``band`` pixels inside the silhouette (where GL's 2 × 2 quads
    take their derivatives partly off the surface)."""
    keep = coverage > 0.99
    for _ in range(band):
        k = keep.copy()
        k[1:] &= keep[:-1]
        k[:-1] &= keep[1:]
        k[:, 1:] &= keep[:, :-1]
        k[:, :-1] &= keep[:, 1:]
        keep = k
    return keep


def seam_error(got: np.ndarray, ref: np.ndarray, cov: np.ndarray) -> float:
    """The worst pixel's colour error over the pixels ``cov``."""
    return float(np.abs(got[..., :3] - ref[..., :3]).max(axis=-1)[cov].max())


SEAM_BOUND = 0.02  # measured: 0.0002–0.0011 bilinear, 0.0067–0.011 trilinear


def seam_frames(doc: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    got = gl_frame(doc)
    ref = render_reference(scene, inputs.env, 0.0, samples=1)
    cov = interior(ref.coverage)
    assert cov.sum() > 1500
    return got, ref.image, cov


@pytest.mark.parametrize("mapping", MAPPINGS)
@pytest.mark.parametrize("filt", ["linear", "trilinear"])
def test_no_seam(mapping: str, filt: str) -> None:
    """A detailed environment on 32-texel maps seen across its seam (camera off the pixel
    grid's symmetry, so 2 × 2 quads straddle it): every pixel two or more inside the
    silhouette within 0.02 of the float64 reference, which filters across the wrap and the
    cube's edges. Measured broken: the equirect sampled with implicit derivatives 0.32, the
    paraboloid with the whole texture's derivatives 0.28, the cube without seamless filtering
    0.032–0.041 (asserted below)."""
    got, ref, cov = seam_frames(seam_scene(mapping, filt))
    assert seam_error(got, ref, cov) < SEAM_BOUND


@pytest.mark.parametrize("filt", ["linear", "trilinear"])
def test_the_seam_test_sees_a_clamped_cube_edge(filt: str) -> None:
    from renderer.gl.context import GL_TEXTURE_CUBE_MAP_SEAMLESS, get_context

    ctx = get_context()
    ctx.disable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
    try:
        got, ref, cov = seam_frames(seam_scene("cube", filt))
    finally:
        ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
    assert seam_error(got, ref, cov) > 1.5 * SEAM_BOUND


@pytest.mark.parametrize("filt", ["linear", "trilinear"])
def test_paraboloid_halves_are_never_mixed(filt: str) -> None:
    """A map whose halves are red and green, seen across the rim: every pixel is red or
    green, none a mix (measured without the half-texel clamp: mixes of 0.39)."""
    doc = seam_scene("dual_paraboloid", filt)
    img = np.zeros((32, 64, 4))
    img[..., 3] = 1
    img[:, :32, 0] = 1  # the +Z half red, the −Z half green
    img[:, 32:, 1] = 1
    doc["textures"] = {"env": exr_data(img)}
    got, _, cov = seam_frames(doc)
    rgb = got[..., :3][cov]
    mixed = np.minimum(rgb[:, 0], rgb[:, 1])
    assert (rgb[:, 0] > 0.5).any() and (rgb[:, 1] > 0.5).any()  # both halves in view
    assert mixed.max() < 2e-3


def test_the_seam_test_sees_a_seam() -> None:
    """The equirect frame filtered with the footprint a naive shader takes — (s, t)
    differences that jump by 1 across the wrap — shows the seam: outside the bound."""
    doc = seam_scene("equirect")
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    ref = render_reference(scene, inputs.env, 0.0, samples=1)
    st, _, _ = reference_coords(scene, inputs.env, 0.0, 0)
    tex = inputs.textures["env"]
    size = np.array([tex.width, tex.height], dtype=np.float64)
    dx = np.zeros_like(st)
    dy = np.zeros_like(st)
    dx[:, :-1] = st[:, 1:] - st[:, :-1]
    dy[:-1] = st[:-1] - st[1:]  # rows are top first: the pixel above is the previous row
    rho = np.maximum(np.linalg.norm(dx * size, axis=-1), np.linalg.norm(dy * size, axis=-1))
    cov = interior(ref.coverage)
    naive = np.zeros_like(ref.image)
    chain = mip_chain(tex.pixels.astype(np.float64))
    border = np.zeros(4)
    rho = np.nan_to_num(rho, nan=0.0)
    naive[cov] = sample(chain, st[cov], "trilinear", ("repeat", "edge"), border, rho[cov])
    assert seam_error(naive, ref.image, cov) > 3 * SEAM_BOUND
