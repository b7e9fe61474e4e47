"""Golden images on llvmpipe, compared with a per-case tolerance (never byte equality).

A pixel is bad where any channel differs by more than ``PIXEL_TOL`` (8-bit sRGB steps); a
case fails where more than ``BAD_FRAC`` of its pixels are bad, any differs by more than
``MAX_TOL``, or the mean signed difference of the RGB over the pixels either image covers
exceeds ``SHIFT_TOL`` (a uniform shift of one step). On failure the diff image is written to
tests/render/failures/. Regenerate with ``pytest tests/render --regenerate-golden``.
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
# Measured (2026-12-17, llvmpipe, LLVM 15.0.6, Mesa 22.3.6, 2 cores): every case rendered with
# LP_NUM_THREADS=1, LP_NUM_THREADS=2, the default, and LP_NATIVE_VECTOR_WIDTH=128 (the SSE
# path, against AVX2's 256) gives byte-identical PNGs: llvmpipe's output does not depend on
# its threads or vector width, so the variance between runs and llvmpipe configurations is 0
# steps. PIXEL_TOL allows one step for rounding that another LLVM or Mesa build may change
# (not measurable here); a uniform shift of one step is caught by SHIFT_TOL (measured mean
# shift: 0). Before these goldens were regenerated the code of 3030876 (float64 environment
# conversions) had moved the sphere-map cases by up to 5 steps on 6.5% of the pixels and
# `combined` by up to 12: the former PIXEL_TOL of 6 let that pass unseen.
PIXEL_TOL, BAD_FRAC, MAX_TOL, SHIFT_TOL = 1, 0.005, 96, 0.05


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
    signed = got.astype(int) - want.astype(int)
    diff = np.abs(signed).max(axis=-1)
    bad = diff > PIXEL_TOL
    covered = (want[..., 3] > 0) | (got[..., 3] > 0)
    shift = float(signed[covered][:, :3].mean()) if covered.any() else 0.0
    if bad.mean() > BAD_FRAC or diff.max() > MAX_TOL or abs(shift) > SHIFT_TOL:
        FAILURES.mkdir(exist_ok=True)
        Image.fromarray(got).save(FAILURES / f"{name}.got.png")
        Image.fromarray(np.minimum(diff * 8, 255).astype(np.uint8)).save(
            FAILURES / f"{name}.diff.png"
        )
        pytest.fail(
            f"{name}: {bad.sum()} bad pixels ({bad.mean():.2%}), max diff {diff.max()}, mean"
            f" shift {shift:+.3f} steps; see {FAILURES}"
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
