"""Single-layer ``replace`` scenes on a real mesh (spot) with asymmetric textures, so that a
wrong rotation direction, v flip or offset shows; and how to compare two frames."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from renderer import reference
from tests.conftest import asset_mesh, asset_texture

SIZE = 128


def spot_scene(assets: Path, layer: dict[str, Any], **extra: Any) -> dict[str, Any]:
    scene: dict[str, Any] = {
        "mesh": asset_mesh(assets, "spot"),
        "camera": {"eye": [1.6, 0.6, 1.9], "target": [0, 0.1, 0], "fov_y_deg": 40},
        "model": {"rotate_deg": [0, -20, 0]},
        "textures": {
            "spot": asset_texture(assets, "spot_texture.png"),
            "pisa": asset_texture(assets, "pisa.jpg"),
        },
        "layers": [{"combine": "replace", **layer}],
        "quality": {"msaa": 0},
        "output": {"width": SIZE, "height": SIZE, "formats": ["png", "glb"], "texcoords": "none"},
    }
    scene.update(extra)
    return scene


MATRIX = {
    "effect": "matrix",
    "texture": "spot",
    "offset": [0.15, -0.1],
    "rotate_deg": 25,
    "scale": [1.6, 0.7],
}
SCROLL = {"effect": "matrix", "texture": "spot", "scale": [1.3, 0.8], "scroll_per_s": [0.23, 0.11]}
SPHERE = {"effect": "sphere_map", "texture": "pisa", "mode": "reflection"}


def erode(mask: np.ndarray, pixels: int = 1) -> np.ndarray:
    """``mask`` without its border: a pixel stays where its 3 × 3 neighbourhood is all set."""
    for _ in range(pixels):
        m = np.pad(mask, 1, constant_values=False)
        out = np.ones_like(mask)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                out &= m[dy : dy + mask.shape[0], dx : dx + mask.shape[1]]
        mask = out
    return mask


def psnr(a: np.ndarray, b: np.ndarray) -> tuple[float, int]:
    """PSNR (dB) of the RGB of two RGBA8 frames over the pixels both cover fully, less a
    one-pixel band at every silhouette (where rasterisers may differ by a pixel); and how many
    pixels that is."""
    both = erode((a[..., 3] == 255) & (b[..., 3] == 255), 1)
    n = int(both.sum())
    if n == 0:
        return -math.inf, 0  # nothing in common: as far apart as frames get
    diff = (a[..., :3][both].astype(np.float64) - b[..., :3][both]) / 255.0
    return reference.psnr(math.sqrt(float(np.mean(diff**2)))), n


def read_rgba8(path: Path) -> np.ndarray:
    """A PNG's pixels, RGBA8 (h, w, 4), top row first."""
    import OpenImageIO as oiio

    return np.asarray(oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8))
