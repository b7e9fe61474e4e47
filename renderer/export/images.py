"""Texture images as the scene files carry them (glb, usdz): 8-bit sRGB PNG, top row first."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from renderer.textures import Texture, linear_to_srgb


def png(tex: Texture) -> tuple[bytes, bool]:
    """The texture as an sRGB 8-bit PNG, top row first (the image orientation of glTF and
    USD), and whether any texel is not opaque. A cube map is one 6n × n strip of its faces in
    GL's order (+X, −X, +Y, −Y, +Z, −Z), each face's first row at the top."""
    from renderer.encode import write_png_oiio

    px = np.concatenate(list(tex.pixels), axis=1) if tex.cube else tex.pixels[::-1]
    rgb = np.rint(linear_to_srgb(px[..., :3]) * 255.0)
    alpha = np.rint(np.clip(px[..., 3:], 0.0, 1.0) * 255.0)
    pixels = np.ascontiguousarray(np.concatenate([rgb, alpha], axis=-1), dtype=np.uint8)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "texture.png"
        write_png_oiio(path, pixels, 6)
        return path.read_bytes(), bool(pixels[..., 3].min() < 255)
