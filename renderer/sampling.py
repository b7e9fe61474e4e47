"""Float64 texture sampling, as GL samples (the reference renderer's, and each effect's
``texels``): mip chains of 2 × 2 box averages (odd sizes average the last row/column with
itself), address modes per axis, nearest, bilinear and trilinear filtering with the mip level
from ``rho``, texels per output pixel."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
Ints = NDArray[np.int64]
Modes = str | tuple[str, str]


def mip_chain(pixels: F64) -> list[F64]:
    levels = [pixels]
    while max(levels[-1].shape[:2]) > 1:
        a = levels[-1]
        if a.shape[0] % 2:
            a = np.concatenate([a, a[-1:]], axis=0)
        if a.shape[1] % 2:
            a = np.concatenate([a, a[:, -1:]], axis=1)
        h, w = a.shape[0] // 2, a.shape[1] // 2
        levels.append(a.reshape(h, 2, w, 2, 4).mean(axis=(1, 3)))
    return levels


def _address(
    i: NDArray[np.int64], n: int, mode: str
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Texel index under an address mode, and whether it is inside (False: border colour)."""
    if mode == "repeat":
        return np.mod(i, n), np.ones(i.shape, dtype=bool)
    if mode == "mirror":
        m = np.mod(i, 2 * n)
        return np.where(m < n, m, 2 * n - 1 - m), np.ones(i.shape, dtype=bool)
    inside = (i >= 0) & (i < n)
    return np.clip(i, 0, n - 1), inside if mode == "border" else np.ones(i.shape, dtype=bool)


def _modes(mode: Modes) -> tuple[str, str]:
    return (mode, mode) if isinstance(mode, str) else mode


def _fetch(img: F64, x: NDArray[np.int64], y: NDArray[np.int64], mode: Modes, border: F64) -> F64:
    h, w = img.shape[:2]
    mx, my = _modes(mode)
    xi, okx = _address(x, w, mx)
    yi, oky = _address(y, h, my)
    texel = img[yi, xi]
    return np.where((okx & oky)[:, None], texel, border)


def bilinear(x: F64, y: F64, fetch: Callable[[Ints, Ints], F64]) -> F64:
    """The bilinear blend at texel-space points (x, y) (texel centres at i + 0.5) of the four
    texels ``fetch(column, row)`` returns, however it addresses them."""
    x, y = x - 0.5, y - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0i, y0i = x0.astype(np.int64), y0.astype(np.int64)
    c00 = fetch(x0i, y0i)
    c10 = fetch(x0i + 1, y0i)
    c01 = fetch(x0i, y0i + 1)
    c11 = fetch(x0i + 1, y0i + 1)
    return np.asarray((c00 * (1 - fx) + c10 * fx) * (1 - fy) + (c01 * (1 - fx) + c11 * fx) * fy)


def sample_level(img: F64, st: F64, linear: bool, mode: Modes, border: F64) -> F64:
    h, w = img.shape[:2]
    u = st[:, 0] * w
    v = st[:, 1] * h
    if not linear:
        return _fetch(img, np.floor(u).astype(np.int64), np.floor(v).astype(np.int64), mode, border)
    return bilinear(u, v, lambda i, j: _fetch(img, i, j, mode, border))


def sample(
    chain: list[F64],
    st: F64,
    filt: str,
    mode: Modes,
    border: F64,
    rho: F64 | None,
) -> F64:
    """Filtered texture value per sample; ``rho`` = texels per output pixel (trilinear)."""
    if filt != "trilinear" or rho is None:
        return sample_level(chain[0], st, filt != "nearest", mode, border)
    return between_levels(
        rho, len(chain), lambda level, sel: sample_level(chain[level], st[sel], True, mode, border)
    )


def between_levels(rho: F64, levels: int, at: Callable[[int, NDArray[np.bool_]], F64]) -> F64:
    """Trilinear blending: the mip level log2(rho) clamped to the chain, each sample the mix
    of ``at(level, selection)`` (bilinear on that level) at the two levels around it."""
    lod = np.clip(np.log2(np.maximum(rho, 1e-30)), 0.0, levels - 1)
    lo = np.floor(lod).astype(np.int64)
    frac = (lod - lo)[:, None]
    out = np.zeros((len(rho), 4))
    for level in np.unique(lo):
        sel = lo == level
        a = at(int(level), sel)
        b = at(min(int(level) + 1, levels - 1), sel)
        out[sel] = a * (1 - frac[sel]) + b * frac[sel]
    return out


def footprint(
    st: F64,
    beside: tuple[F64, F64],
    size: tuple[int, int],
    periodic: tuple[bool, bool] = (False, False),
) -> F64:
    """Texels per output pixel: the larger step in (s, t) to the sample one pixel to the side
    and the one above, in texels of a ``size`` (w, h) texture. Along an axis whose coordinate
    wraps by itself (``periodic``: an equirect map's s), a step is taken the short way round."""
    scale = np.array(size, dtype=np.float64)
    steps = []
    for other in beside:
        step = other - st
        for axis, wraps in enumerate(periodic):
            if wraps:
                step[:, axis] -= np.round(step[:, axis])
        steps.append(np.linalg.norm(step * scale, axis=1))
    return np.asarray(np.maximum(*steps))


Chains = dict[Any, Any]
