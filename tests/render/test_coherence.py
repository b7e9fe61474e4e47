"""Frame coherence (DESIGN §21): a static view's frames re-shaded from a visibility buffer
agree with the forward path (``frame_coherence: off``) for every effect × MSAA 0/4 × texgen
stage — frames within PSNR 60 dB, the QA mask and the exported coordinates identical —; the
static-view test turns it on and off; and hard meshes (slivers, sub-pixel triangles, a mesh
1e6 from the origin) re-shade without holes or NaN."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer.coherence import frame_coherent, static_view
from renderer.effects.projector import ProjectorEffect
from renderer.encode import read_image
from renderer.inputs import load_inputs
from renderer.render import render_scene
from schemas import parse_scene
from tests.render.test_environment import env_textures

SIZE = 40
PSNR_MIN = 60.0
SCROLL = {  # the animated layer that gives a scene two distinct frame times
    "effect": "matrix",
    "texture": "checker",
    "scroll_per_s": [0.13, 0.05],
    "rotate_deg_per_s": 9,
    "combine": "modulate",
    "strength": 0.6,
}
PROJECTOR = {
    "effect": "projector",
    "texture": "grid",
    "eye": [1.5, 1.0, 2.5],
    "target": [0, 0, 0],
    "fov_y_deg": 35,
    "backface": "normal",
    "occlusion": {"mode": "depth", "resolution": 64, "filter": "pcf3"},
    "falloff": {"mode": "linear", "range": 8},
    "edge_softness": 0.1,
    "combine": "add",
}
EFFECTS: dict[str, list[dict[str, Any]]] = {
    "matrix_uv": [{**SCROLL, "texture": "grid", "combine": "replace", "strength": 1}],
    "matrix_normal_eye": [
        {"effect": "matrix", "texture": "grid", "source": "normal_eye", "scale": [0.5, 0.5]},
        SCROLL,
    ],
    "matrix_position_eye": [
        {"effect": "matrix", "texture": "grid", "source": "position_eye", "rotate_deg": 20},
        SCROLL,
    ],
    "projector": [PROJECTOR, SCROLL],
    "projector_lighting_ortho": [
        {**PROJECTOR, "backface": "lighting", "projection": "orthographic", "occlusion": "none"},
        SCROLL,
    ],
    "sphere_map_normal": [{"effect": "sphere_map", "texture": "grid", "mode": "normal"}, SCROLL],
    "sphere_map_reflection": [
        {"effect": "sphere_map", "texture": "grid", "mode": "reflection"},
        SCROLL,
    ],
    **{
        f"environment_{m}": [
            {"effect": "environment", "texture": "env", "mapping": m, "combine": "mix"},
            SCROLL,
        ]
        for m in ("equirect", "cube", "dual_paraboloid")
    },
    "environment_normal": [
        {"effect": "environment", "texture": "env", "mapping": "equirect", "vector": "normal"},
        SCROLL,
    ],
}


def scene_doc(layers: list[dict[str, Any]], **quality: Any) -> dict[str, Any]:
    textures: dict[str, Any] = {
        "grid": {"builtin": "uv-grid", "size": 64},
        "checker": {"builtin": "checker", "size": 32},
    }
    if any(layer["effect"] == "environment" for layer in layers):
        mapping = next(lay["mapping"] for lay in layers if lay["effect"] == "environment")
        textures.update(env_textures(mapping, 16))
    return {
        "mesh": {"builtin": "sphere", "subdivisions": 3},
        "model": {"rotate_deg": [10, 25, 0]},
        "camera": {"eye": [0.3, 0.6, 3.0], "target": [0, 0, 0], "fov_y_deg": 45},
        "textures": textures,
        "layers": layers,
        "frames": {"times": [0.0, 0.7]},
        "output": {
            "width": SIZE,
            "height": SIZE,
            "formats": ["exr"],
            "exr_type": "float",
            "texcoords": "npz",
        },
        "report": {"mask": True},
        "quality": quality,
    }


def render(doc: dict[str, Any], out: Path, mode: str) -> dict[str, Any]:
    doc = {**doc, "quality": {**doc["quality"], "frame_coherence": mode}}
    report = render_scene(parse_scene(doc), out)
    assert report["gl_error"] == "GL_NO_ERROR"
    assert report["work"]["nonfinite_pixels"] == 0
    return report


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    rmse = float(np.sqrt(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)))
    return math.inf if rmse == 0 else -20 * math.log10(rmse)


def frames(out: Path, n: int) -> list[np.ndarray]:
    return [read_image(out / f"frame_{k:04d}.exr") for k in range(n)]


def agree(doc: dict[str, Any], tmp_path: Path, n: int = 2) -> list[float]:
    """Render ``doc`` both ways; check the counters, the mask and the coordinates; the PSNR
    of each frame of ``auto`` against ``off``."""
    on = render(doc, tmp_path / "auto", "auto")
    off = render(doc, tmp_path / "off", "off")
    assert (on["work"]["visibility_passes"], on["work"]["frames_reshaded"]) == (1, n)
    assert on["work"]["coherence_fallback"] is None  # re-shaded throughout, not given up
    assert (off["work"]["visibility_passes"], off["work"]["frames_reshaded"]) == (0, 0)
    assert on["layers"] == off["layers"]
    mask_on = np.asarray(Image.open(tmp_path / "auto" / "mask.png"))
    mask_off = np.asarray(Image.open(tmp_path / "off" / "mask.png"))
    assert np.array_equal(mask_on, mask_off)
    with (
        np.load(tmp_path / "auto" / "texcoords.npz") as a,
        np.load(tmp_path / "off" / "texcoords.npz") as b,
    ):
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:
            assert np.array_equal(a[name], b[name]), name
    got, want = frames(tmp_path / "auto", n), frames(tmp_path / "off", n)
    for g, w in zip(got, want, strict=True):
        assert np.isfinite(g).all()
        # coverage: no hole and no spill (alpha is 1 inside, 0 outside, fractions at edges)
        assert np.abs(g[..., 3] - w[..., 3]).max() < 1e-3
    return [psnr(g, w) for g, w in zip(got, want, strict=True)]


@pytest.mark.gl
@pytest.mark.parametrize("stage", ["vertex", "fragment"])
@pytest.mark.parametrize("msaa", [0, 4])
@pytest.mark.parametrize("effect", sorted(EFFECTS))
def test_agreement(effect: str, msaa: int, stage: str, tmp_path: Path) -> None:
    doc = scene_doc(EFFECTS[effect], msaa=msaa, texgen_stage=stage)
    for k, db in enumerate(agree(doc, tmp_path)):
        assert db >= PSNR_MIN, f"frame {k}: {db:.1f} dB"


@pytest.mark.gl
@pytest.mark.parametrize("msaa", [0, 4])
def test_agreement_projective_divide_vertex(msaa: int, tmp_path: Path) -> None:
    """The per-vertex divide (the affine artifact) forces the projector's texgen per vertex."""
    doc = scene_doc(EFFECTS["projector"], msaa=msaa, projective_divide="vertex")
    for k, db in enumerate(agree(doc, tmp_path)):
        assert db >= PSNR_MIN, f"frame {k}: {db:.1f} dB"


@pytest.mark.gl
def test_supersampled_and_background(tmp_path: Path) -> None:
    """Supersampling re-shades the big image and box-filters it as the forward path does; a
    background colour fills what no triangle covers, and the edge samples' share of it."""
    doc = scene_doc(EFFECTS["matrix_normal_eye"], msaa=4, supersample=2)
    doc["output"]["background"] = [0.2, 0.3, 0.9, 1.0]
    for k, db in enumerate(agree(doc, tmp_path)):
        assert db >= PSNR_MIN, f"frame {k}: {db:.1f} dB"


@pytest.mark.gl
@pytest.mark.assets
def test_golden_unchanged_with_off(assets: Path, tmp_path: Path) -> None:
    """``off`` draws the goldens' animated case forward, as it was drawn when they were made,
    and ``auto`` (re-shaded) still matches them."""
    import json

    from renderer.compare import compare_frame, read_pixels
    from schemas.expect import Expect
    from tests.render import scenes

    golden = Path(__file__).parent / "golden"
    tolerances = json.loads((golden / "spot_scroll.json").read_text())["expect"]
    expect = Expect.model_validate({**tolerances, "references": {"0": {"asset": "0" * 64}}})

    for mode in ("off", "auto"):
        doc = scenes.spot_scroll(assets)
        doc["quality"] = {**doc["quality"], "frame_coherence": mode}
        report = render_scene(parse_scene(doc), tmp_path / mode)
        assert report["work"]["frames_reshaded"] == (2 if mode == "auto" else 0)
        for k in range(2):
            name = f"frame_{k:04d}.png"
            got = read_pixels(tmp_path / mode / name)
            want = read_pixels(golden / "spot_scroll" / name)
            c = compare_frame(k, got, want, expect, reference=name).comparison
            assert c.verdict == "pass", (mode, c)


@pytest.mark.gl
def test_too_big_for_the_lists_draws_forward(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where the per-pixel entries would pass the memory bound the job draws forward."""
    from renderer.gl import coherence

    monkeypatch.setattr(coherence, "MAX_BYTES", SIZE * SIZE * 16 * 5)  # under 4 entries × 2
    report = render(scene_doc(EFFECTS["matrix_uv"], msaa=4), tmp_path, "auto")
    assert report["work"]["visibility_passes"] == 0 and report["work"]["frames_reshaded"] == 0
    report = render(scene_doc(EFFECTS["matrix_uv"], msaa=0), tmp_path / "one", "auto")
    assert report["work"]["frames_reshaded"] == 2  # 1 entry × 2 fits


# -- static-view detection (no GL) -----------------------------------------------------------


def detect(doc: dict[str, Any]) -> bool:
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    times = scene.times() if scene.animated() else scene.times()[:1]
    return frame_coherent(scene.knobs(), scene.layers, inputs.env_at, times)


def small(layers: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    doc = scene_doc(layers)
    doc["mesh"] = {"builtin": "sphere", "subdivisions": 1}
    doc.update(extra)
    return doc


def test_static_view_turns_it_on() -> None:
    # a sphere map depends on the view, but the view holds: on
    assert detect(small(EFFECTS["sphere_map_reflection"]))
    assert detect(small(EFFECTS["projector"]))


def test_one_frame_time_or_off_turns_it_off() -> None:
    assert not detect(small([{"effect": "sphere_map", "texture": "grid"}]))  # nothing moves
    assert not detect(small(EFFECTS["matrix_uv"], frames={"times": [0.5, 0.5]}))
    doc = small(EFFECTS["matrix_uv"])
    doc["quality"] = {"frame_coherence": "off"}
    assert not detect(doc)


def test_moving_camera_turns_it_off() -> None:
    doc = small(EFFECTS["sphere_map_reflection"])
    doc["camera"] = {**doc["camera"], "orbit": {"frames": 2}}
    assert not detect(doc)


def test_moving_model_or_projector_turns_it_off(monkeypatch: pytest.MonkeyPatch) -> None:
    """No schema field moves a model or a projector today: the test moves them underneath."""
    scene = parse_scene(small(EFFECTS["projector"]))
    inputs = load_inputs(scene)
    times = scene.times()
    assert static_view(scene.layers, inputs.env_at, times)

    turned = inputs.env.model @ np.diag([1.0, 1.0, 1.0 + 1e-9, 1.0])
    moved = inputs.env.__class__(**{**inputs.env.__dict__, "model": turned})
    assert not static_view(scene.layers, lambda k: moved if k else inputs.env, times)

    base = ProjectorEffect.pose

    def swinging(self: Any, layer: Any, env: Any, t: float) -> Any:
        return base(self, layer, env, t) + t  # the projector's pose follows the time

    monkeypatch.setattr(ProjectorEffect, "pose", swinging)
    assert not static_view(scene.layers, inputs.env_at, times)


# -- hard meshes --------------------------------------------------------------------------------


def inline(positions: np.ndarray, indices: np.ndarray, uvs: np.ndarray) -> dict[str, Any]:
    return {
        "positions": positions.tolist(),
        "indices": indices.tolist(),
        "uvs": uvs.tolist(),
    }


def grid_mesh(n: int, offset: float = 0.0, jitter: float = 0.0) -> dict[str, Any]:
    """An n × n grid of quads over [−1, 1]², at z = 0, moved by ``offset`` on every axis."""
    rng = np.random.default_rng(7)
    g = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(g, g)
    z = jitter * rng.standard_normal(x.shape)
    pos = np.stack([x, y, z], axis=-1).reshape(-1, 3) + offset
    uv = np.stack([(x + 1) / 2, (y + 1) / 2], axis=-1).reshape(-1, 2)
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    quads = np.stack([i, i + 1, i + n + 2, i, i + n + 2, i + n + 1], axis=-1).reshape(-1, 3)
    return inline(pos, quads, uv)


def slivers(k: int) -> dict[str, Any]:
    """A fan of k long thin triangles round the origin (each a sliver, degrees wide)."""
    angles = np.linspace(0, 2 * np.pi, k + 1)
    rim = np.stack([np.cos(angles), np.sin(angles), 0 * angles], axis=-1)
    pos = np.vstack([[0.0, 0.0, 0.0], rim])
    uv = 0.5 + 0.5 * pos[:, :2]
    idx = np.stack([np.zeros(k, int), np.arange(1, k + 1), np.arange(2, k + 2)], axis=-1)
    return inline(pos, idx, uv)


def ground(n: int) -> dict[str, Any]:
    """A plane 2000 wide seen at a grazing angle: its horizon crosses the image, where a
    triangle's barycentrics a pixel beyond it have no finite value."""
    mesh = grid_mesh(n)
    pos = np.array(mesh["positions"])
    mesh["positions"] = np.stack([pos[:, 0] * 1000, -0.5 + 0 * pos[:, 0], pos[:, 1] * 1000], -1)
    mesh["positions"] = mesh["positions"].tolist()
    return mesh


HARD = {
    "subpixel": (grid_mesh(96, jitter=0.02), 0.0),  # 18k triangles on 40² pixels
    "horizon": (ground(40), 0.0),
    "slivers": (slivers(720), 0.0),
    "far_from_origin": (grid_mesh(6, offset=1e6, jitter=0.05), 1e6),
}


@pytest.mark.gl
@pytest.mark.parametrize("msaa", [0, 4])
@pytest.mark.parametrize("case", sorted(HARD))
def test_hard_meshes(case: str, msaa: int, tmp_path: Path) -> None:
    mesh, at = HARD[case]
    doc = scene_doc(
        [{**SCROLL, "texture": "grid", "combine": "modulate", "strength": 1}], msaa=msaa
    )
    doc["mesh"] = mesh
    doc["model"] = {"rotate_deg": [0, 0, 0]}
    doc["camera"] = {"eye": [at + 0.2, at - 0.3, at + 2.2], "target": [at, at, at]}
    for k, db in enumerate(agree(doc, tmp_path)):
        assert db >= PSNR_MIN, f"frame {k}: {db:.1f} dB"


# -- the forward path takes over (DESIGN §24) -------------------------------------------------


@pytest.mark.gl
@pytest.mark.parametrize("where", ["setup", "second_frame"])
def test_a_reshade_failure_falls_back_to_forward(
    where: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A re-shade the GL cannot do (a program that does not link, a GL error while drawing)
    is no failed job: the forward path draws the rest, and the report says why."""
    import moderngl

    from renderer.gl import coherence
    from renderer.gl.programs import ShaderCompileError

    doc = scene_doc(EFFECTS["sphere_map_normal"], msaa=4)
    off = render(doc, tmp_path / "off", "off")
    if where == "setup":

        def refuse(*args: Any, **kwargs: Any) -> None:
            raise ShaderCompileError("0:1(1): error: no such thing\nsecond line")

        monkeypatch.setattr(coherence.Coherence, "__init__", refuse)
    else:
        real = coherence.Coherence.draw

        def fail_later(self: coherence.Coherence, mvp: Any) -> None:
            if self.frames_reshaded:
                raise moderngl.Error("glDrawArrays: GL_OUT_OF_MEMORY")
            real(self, mvp)

        monkeypatch.setattr(coherence.Coherence, "draw", fail_later)
    on = render(doc, tmp_path / "auto", "auto")
    work = on["work"]
    if where == "setup":
        assert work["coherence_fallback"] == "ShaderCompileError: 0:1(1): error: no such thing"
        assert (work["visibility_passes"], work["frames_reshaded"]) == (0, 0)
        for g, w in zip(frames(tmp_path / "auto", 2), frames(tmp_path / "off", 2), strict=True):
            assert np.array_equal(g, w)  # forward throughout: the same draws
    else:
        assert work["coherence_fallback"] == "Error: glDrawArrays: GL_OUT_OF_MEMORY"
        assert (work["visibility_passes"], work["frames_reshaded"]) == (1, 1)
        for g, w in zip(frames(tmp_path / "auto", 2), frames(tmp_path / "off", 2), strict=True):
            assert psnr(g, w) >= PSNR_MIN
    assert on["layers"] == off["layers"]
