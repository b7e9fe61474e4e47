"""The banded 8-bit conversion (``encode.to_png8_pixels``, a band of rows at a time) gives the
bytes of the whole-frame conversion it replaced, kept here as the reference: every frame
shape against the band size (one row, one column, a width over the band, a height not a
multiple of it) × values at and beside every quantisation boundary, out of range and special."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.typing import NDArray

from renderer import encode


def whole_frame(frame: NDArray[np.float32]) -> NDArray[np.uint8]:
    """The conversion before the bands (main ced200c), unchanged."""
    h, w, _ = frame.shape
    with np.errstate(over="ignore"):
        idx = np.multiply(frame, np.float32(encode.LUT_STEPS))
    np.clip(idx, np.float32(0), np.float32(encode.LUT_STEPS), out=idx)
    idx += np.float32(0.5)
    codes = idx.astype(np.uint16).reshape(-1, 4)
    tables = encode.png8_tables()
    out = np.empty((h * w, 4), dtype=np.uint8)
    for c in range(4):
        np.take(tables[c], codes[:, c], out=out[:, c])
    return out.reshape(h, w, 4)


def values(n: int, seed: int) -> NDArray[np.float32]:
    """``n`` values: a third uniform over [-0.1, 1.1], a third on the code boundaries
    (i + ½) / 65535 nudged one ulp either way, a third exactly i / 65535; specials mixed in."""
    rng = np.random.default_rng(seed)
    i = rng.integers(0, encode.LUT_STEPS + 1, n)
    edge = ((i + 0.5) / encode.LUT_STEPS).astype(np.float32)
    step = rng.choice(np.array([-np.inf, np.inf], dtype=np.float32), n)
    kinds = [
        rng.uniform(-0.1, 1.1, n).astype(np.float32),
        np.nextafter(edge, step).astype(np.float32),
        (i / encode.LUT_STEPS).astype(np.float32),
    ]
    v = np.choose(rng.integers(0, 3, n), kinds).astype(np.float32)
    specials = np.array([0.0, -0.0, 1.0, 1e-42, -1e-42, 3e38, -3e38, 1 + 1e-7], np.float32)
    v[rng.integers(0, n, min(n, 64))] = rng.choice(specials, min(n, 64))
    return v


BAND = encode.CHUNK_PIXELS
WIDTHS = [1, 3, 257, BAND + 5]
HEIGHTS = [1, 2, 7]


@pytest.mark.parametrize(("w", "h"), list(itertools.product(WIDTHS, HEIGHTS)))
def test_bands_give_the_whole_frames_bytes(w: int, h: int) -> None:
    frame = values(h * w * 4, seed=w * 31 + h).reshape(h, w, 4)
    np.testing.assert_array_equal(encode.to_png8_pixels(frame), whole_frame(frame))


@pytest.mark.parametrize("h", [1, BAND // 256 - 1, BAND // 256, BAND // 256 + 1, 700])
def test_heights_around_the_band_at_256_wide(h: int) -> None:
    frame = values(h * 256 * 4, seed=h).reshape(h, 256, 4)
    np.testing.assert_array_equal(encode.to_png8_pixels(frame), whole_frame(frame))


def test_a_strided_view_converts_as_its_copy() -> None:
    base = values(64 * 80 * 4, seed=9).reshape(64, 80, 4)
    view = base[::-1]  # rows read back bottom first, flipped: what the GL read gives
    np.testing.assert_array_equal(encode.to_png8_pixels(view), whole_frame(view.copy()))
