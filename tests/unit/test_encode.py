"""The PNG quantiser's table path against the float sRGB formula, and the sanitizer."""

from __future__ import annotations

import numpy as np

from renderer import encode
from renderer.textures import linear_to_srgb


def float_path(frame: np.ndarray) -> np.ndarray:
    rgb = linear_to_srgb(frame[..., :3])
    a = np.clip(frame[..., 3:], 0.0, 1.0)
    return np.asarray(np.rint(np.concatenate([rgb, a], axis=-1) * 255.0), dtype=np.uint8)


def test_png8_table_matches_float_formula_within_one_code() -> None:
    rng = np.random.default_rng(7)
    frame = (rng.random((128, 128, 4), dtype=np.float32) * 1.4 - 0.2).astype(np.float32)
    frame[0, :8, :] = [0.0, 1.0, 0.5, 1e-6]
    got = encode.to_png_pixels(frame, 8)
    want = float_path(frame)
    diff = np.abs(got.astype(np.int32) - want.astype(np.int32))
    assert diff.max() <= 1
    assert (diff > 0).mean() < 0.005
    np.testing.assert_array_equal(got[0, :8], want[0, :8])  # 0, 1 and ½ exactly
    ramp = np.linspace(0, 1, 4096, dtype=np.float32)
    codes = encode.to_png_pixels(np.stack([ramp] * 4, -1)[None], 8)[0, :, 0]
    assert (np.diff(codes.astype(np.int32)) >= 0).all()  # monotone


def test_sanitize_counts_and_zeroes_nonfinite_pixels() -> None:
    frame = np.ones((4, 4, 4), dtype=np.float32)
    same, bad = encode.sanitize(frame)
    assert bad == 0 and same is frame
    frame[1, 2, 0] = np.nan
    frame[3, 3, 3] = np.inf
    frame[0, 0, 1] = -np.inf
    clean, bad = encode.sanitize(frame)
    assert bad == 3
    assert np.isfinite(clean).all() and clean[1, 2, 0] == 0
    big = np.full((2, 2, 4), 3e38, dtype=np.float32)  # finite, but its sum overflows float32
    assert encode.sanitize(big)[1] == 0
