"""Golden images on llvmpipe, compared with a per-case tolerance (never byte equality).

A pixel is bad where any channel differs by more than ``pixel_tol`` (8-bit sRGB steps); a
case fails where more than ``bad_frac`` of its pixels are bad or any differs by more than
``max_tol``. On failure the diff image is written to tests/render/failures/. Regenerate with
``pytest tests/render --regenerate-golden``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer.encode import read_image
from renderer.render import render_scene
from schemas import parse_scene
from tests.render import scenes

GOLDEN = Path(__file__).parent / "golden"
FAILURES = Path(__file__).parent / "failures"

CASES: dict[str, tuple[Callable[[Path], dict[str, Any]], int]] = {
    "spot_scroll": (scenes.spot_scroll, 2),
    "bunny_projector_normal": (lambda a: scenes.bunny_projector(a, "normal"), 1),
    "bunny_projector_lighting": (lambda a: scenes.bunny_projector(a, "lighting"), 1),
    "bunny_projector_none": (lambda a: scenes.bunny_projector(a, "none"), 1),
    "teapot_sphere_normal": (lambda a: scenes.teapot_sphere(a, "normal"), 1),
    "teapot_sphere_reflection": (lambda a: scenes.teapot_sphere(a, "reflection"), 1),
    "combined": (scenes.combined, 1),
    "teapot_environment_equirect": (lambda a: scenes.teapot_environment(a, "equirect"), 1),
    "teapot_environment_cube": (lambda a: scenes.teapot_environment(a, "cube"), 1),
    "teapot_environment_dual_paraboloid": (
        lambda a: scenes.teapot_environment(a, "dual_paraboloid"),
        1,
    ),
}
PIXEL_TOL, BAD_FRAC, MAX_TOL = 6, 0.005, 96


def compare(name: str, got: np.ndarray, regenerate: bool) -> None:
    path = GOLDEN / f"{name}.png"
    if regenerate or not path.exists():
        GOLDEN.mkdir(exist_ok=True)
        Image.fromarray(got).save(path)
        if not regenerate:
            pytest.fail(f"no golden image {path.name}: wrote it; check it and commit")
        return
    want = np.asarray(Image.open(path))
    assert want.shape == got.shape
    diff = np.abs(want.astype(int) - got.astype(int)).max(axis=-1)
    bad = diff > PIXEL_TOL
    if bad.mean() > BAD_FRAC or diff.max() > MAX_TOL:
        FAILURES.mkdir(exist_ok=True)
        Image.fromarray(got).save(FAILURES / f"{name}.got.png")
        Image.fromarray(np.minimum(diff * 8, 255).astype(np.uint8)).save(
            FAILURES / f"{name}.diff.png"
        )
        pytest.fail(
            f"{name}: {bad.sum()} bad pixels ({bad.mean():.2%}), max diff {diff.max()}; "
            f"see {FAILURES}"
        )


@pytest.mark.gl
@pytest.mark.assets
@pytest.mark.parametrize("case", sorted(CASES))
def test_golden(case: str, assets: Path, tmp_path: Path, regenerate: bool) -> None:
    make, frames = CASES[case]
    report = render_scene(parse_scene(make(assets)), tmp_path)
    assert report["work"]["nonfinite_pixels"] == 0
    assert report["gl_error"] == "GL_NO_ERROR"
    for k in range(frames):
        got = np.asarray(Image.open(tmp_path / f"frame_{k:04d}.png"))
        compare(f"{case}_{k}", got, regenerate)
        exr = read_image(tmp_path / f"frame_{k:04d}.exr")
        assert np.isfinite(exr).all()


def mean_light(path: Path, box: tuple[slice, slice]) -> float:
    img = np.asarray(Image.open(path)).astype(float)[..., :3]
    return float(img[box].mean())


@pytest.mark.gl
@pytest.mark.assets
def test_shine_through_shows_without_fix_only(assets: Path, tmp_path: Path) -> None:
    """Seen from behind, the bunny faces away from the projector: with backface ``none`` the
    spot shines through onto the far side; ``normal`` and ``lighting`` keep it dark."""
    light = {}
    for mode in ("none", "normal", "lighting"):
        out = tmp_path / mode
        report = render_scene(parse_scene(scenes.bunny_projector(assets, mode)), out)
        light[mode] = mean_light(out / "frame_0000.png", (slice(30, 66), slice(30, 66)))
        if mode != "none":
            assert report["layers"][0]["masked_vertices"] > 0.3 * report["mesh"]["vertices"]
    base = 63.5  # the base colour 0.05 in 8-bit sRGB (background pixels are 0)
    assert max(light["normal"], light["lighting"]) <= base + 2, light
    assert light["none"] > max(light["normal"], light["lighting"]) + 100, light
