"""A projector's back-face modes seen from behind (the goldens themselves are a ``texgen
test`` suite now: tests/render/golden, run by tests/render/test_golden_suite.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from renderer.render import render_scene
from schemas import parse_scene
from tests.render import scenes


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
