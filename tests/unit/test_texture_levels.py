"""8- and 16-bit textures go to linear light through a table of their codes' values
(``textures.srgb_levels_to_linear``): bit for bit the formula on every texel, for decoded
PNGs and JPEGs of every code, and the formula itself where values are not codes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from renderer.encode import write_png_oiio
from renderer.textures import decode_image, srgb_levels_to_linear, srgb_to_linear
from schemas import DEFAULT_LIMITS


@pytest.mark.parametrize(("dtype", "steps"), [(np.uint8, 255), (np.uint16, 65535)])
def test_a_decoded_png_is_the_formula_bit_for_bit(tmp_path: Path, dtype: type, steps: int) -> None:
    rng = np.random.default_rng(5)
    codes = rng.integers(0, steps + 1, size=(64, 96, 4)).astype(dtype)
    codes.reshape(-1, 4)[:256, 0] = np.arange(256) * (steps // 255)  # every 8-bit level
    codes[..., 3] = steps  # opaque: OIIO keeps colour as stored
    path = tmp_path / "t.png"
    write_png_oiio(path, codes, 6)
    assert_the_formula(path.read_bytes())


def assert_the_formula(data: bytes) -> None:
    """The texture is the formula in float64 on what OIIO decodes, as before the table."""
    tex = decode_image(data, "/t", DEFAULT_LIMITS, linear=False)
    raw = decode_image(data, "/t", DEFAULT_LIMITS, linear=True)
    exact = np.asarray(srgb_to_linear(raw.pixels[..., :3].astype(np.float64)), np.float32)
    assert np.array_equal(tex.pixels[..., :3], exact)


def test_the_table_is_the_formula_and_values_off_the_codes_take_the_formula() -> None:
    levels = np.asarray(np.arange(256, dtype=np.float32) * np.float32(1 / 255), np.float64)
    rng = np.random.default_rng(6)
    c = levels[rng.integers(0, 256, size=(300, 200, 3))]
    assert np.array_equal(srgb_levels_to_linear(c, 255), srgb_to_linear(c))
    off = c.copy()
    off[7, 7, 1] = 0.5  # not a code's value
    assert np.array_equal(srgb_levels_to_linear(off, 255), srgb_to_linear(off))


def test_the_assets_textures(assets: Path) -> None:
    for path in sorted((assets / "textures").iterdir()):
        assert_the_formula(path.read_bytes())
