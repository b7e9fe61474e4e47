"""Frame files: PNG (sRGB, 8/16-bit) and EXR (linear, half/float) through OpenImageIO, and
8-bit PNG at the fast level through fpng (the same pixels).

Frames arrive as linear RGBA float32, top row first; files are written top row first.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from renderer.textures import linear_to_srgb
from schemas.output import Output

F32 = NDArray[np.float32]


def sanitize(frame: F32) -> tuple[F32, int]:
    """Replace non-finite values by 0 and count the pixels that held one (a counter the
    report carries and the tests require to be 0). A finite sum proves every value finite
    (NaN and ±Inf propagate), so the per-value check runs only when the sum is not."""
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(frame.sum(dtype=np.float64)):
            return frame, 0
    bad = ~np.isfinite(frame)
    count = int(bad.any(axis=-1).sum())
    return (np.where(bad, 0.0, frame).astype(np.float32) if count else frame), count


LUT_STEPS = 65535


@cache
def srgb8_lut() -> NDArray[np.uint8]:
    """8-bit sRGB code of each linear value i / 65535. The linear step is 1/65535, so the
    table's answer is off by at most 12.92 · 255 / 65535 / 2 ≈ 0.025 of a code before the final
    rounding: it can differ from the float path by 1 code only where that path lands within
    0.025 of a rounding boundary."""
    lin = np.arange(LUT_STEPS + 1, dtype=np.float64) / LUT_STEPS
    return np.asarray(np.rint(linear_to_srgb(lin) * 255.0), dtype=np.uint8)


@cache
def png8_tables() -> NDArray[np.uint8]:
    """(4, 65536): the 8-bit code of each quantised linear value i / 65535, per channel —
    sRGB for colour, the straight linear code (i·255 + 32767) // 65535 for alpha."""
    alpha = (np.arange(LUT_STEPS + 1, dtype=np.uint32) * 255 + LUT_STEPS // 2) // LUT_STEPS
    colour = srgb8_lut()
    return np.stack([colour, colour, colour, alpha.astype(np.uint8)])


CHUNK_PIXELS = 1 << 16
"""Pixels converted per step by ``to_png8_pixels``: its float32 scratch (1 MiB) and codes stay
in the cache, where one pass per step over the whole 1024² frame (16 MiB a pass) went to memory
(2.5× the speed at 1024², the same bytes)."""


def to_png8_pixels(frame: F32) -> NDArray[np.uint8]:
    """8-bit sRGB through 65536-entry tables: the frame quantised to 16 bits (× 65535 in
    float32, clamped, + 0.5, truncated), then one table look-up per channel (instead of the
    float pow of ``linear_to_srgb``; 2× the speed of a look-up of all three colour channels at
    once), a band of rows at a time."""
    h, w, _ = frame.shape
    out = np.empty((h, w, 4), dtype=np.uint8)
    rows = max(1, CHUNK_PIXELS // max(w, 1))
    scratch = np.empty((min(rows, h), w, 4), dtype=np.float32)
    codes = np.empty((min(rows, h) * w, 4), dtype=np.uint16)
    tables = png8_tables()
    top = np.float32(LUT_STEPS)
    for y in range(0, h, rows):
        n = min(rows, h - y)
        idx = scratch[:n]
        with np.errstate(over="ignore"):  # a value past 65535 is clamped to it below
            np.multiply(frame[y : y + n], top, out=idx)
        np.clip(idx, np.float32(0), top, out=idx)
        idx += np.float32(0.5)
        band = codes[: n * w]
        band[...] = idx.reshape(-1, 4)  # a truncating cast, as astype
        dst = out[y : y + n].reshape(-1, 4)
        for c in range(4):
            np.take(tables[c], band[:, c], out=dst[:, c])
    return out


def to_png_pixels(frame: F32, bits: int) -> NDArray[np.uint8] | NDArray[np.uint16]:
    """sRGB-encode colour, keep alpha linear (straight), quantise to 8 or 16 bits."""
    if bits == 8:
        return to_png8_pixels(frame)
    out = np.empty(frame.shape, dtype=np.float32)
    out[..., :3] = linear_to_srgb(frame[..., :3])
    out[..., 3] = np.clip(frame[..., 3], 0.0, 1.0)
    top = 255.0 if bits == 8 else 65535.0
    q = np.rint(out * top)
    if bits == 8:
        return np.asarray(q, dtype=np.uint8)
    return np.asarray(q, dtype=np.uint16)


def _write(
    path: Path, pixels: NDArray[np.generic], fmt: Any, attributes: dict[str, object]
) -> None:
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    for key, value in attributes.items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), spec):
        raise OSError(f"cannot write {path}: {oiio.geterror()}")
    try:
        if not out.write_image(np.ascontiguousarray(pixels)):
            raise OSError(f"cannot write {path}: {out.geterror()}")
    finally:
        out.close()


FPNG_LEVEL = 1
"""The compression level at which 8-bit frames go through fpng (Rich Geldreich's fast PNG
encoder): 8–17× faster than OIIO's zlib level 1 at 1024², a few % larger or smaller
(bench/png.py), and the same pixels — OIIO de-associates partial alpha when it writes a PNG,
and ``deassociate_like_oiio`` does exactly that first. Other levels, and 16-bit frames, go
through OIIO's libpng."""


@cache
def _fpng() -> Any:
    try:
        import fpng

        return fpng
    except ImportError:  # no wheel for this platform: OIIO writes every level
        return None


@cache
def oiio_deassociation() -> NDArray[np.uint8]:
    """``table[alpha, code]``: the 8-bit colour code OIIO's PNG writer stores for ``code``
    under partial ``alpha`` (it divides colour by alpha: both to float by × (1/255), the
    quotient clamped to [0, 1], × 255, rounded to nearest even — all in float32; alpha 0
    keeps the code). tests/unit/test_png_export.py checks every (code, alpha) pair against
    OIIO itself."""
    f32 = np.float32
    unit = np.arange(256, dtype=f32) * (f32(1) / f32(255))
    alpha = np.where(unit > 0, unit, f32(1))[:, None]  # row 0 is replaced below
    quotient = np.clip(unit[None, :] / alpha, f32(0), f32(1))
    table: NDArray[np.uint8] = np.rint(quotient * f32(255)).astype(np.uint8)
    table[0] = np.arange(256, dtype=np.uint8)
    return table


def deassociate_like_oiio(pixels: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The pixels OIIO would store for these, in place: colour de-associated where alpha is
    partial (antialiased edges over a transparent background)."""
    pixels = np.ascontiguousarray(pixels)  # itself where it is already (the usual case)
    flat = pixels.reshape(-1, 4)
    partial = np.flatnonzero((flat[:, 3] - np.uint8(1)) < np.uint8(254))  # alpha in 1..254
    if len(partial):  # the few edge pixels, by index (a boolean mask over 1M pixels: 5× slower)
        sel = flat[partial]
        sel[:, :3] = oiio_deassociation()[sel[:, 3:4], sel[:, :3]]
        flat[partial] = sel
    return pixels


def write_png(path: Path, frame: F32, *, bits: int = 8, compression: int = 6) -> None:
    fast = _fpng() if bits == 8 and compression == FPNG_LEVEL else None
    if fast is not None:
        path.write_bytes(fast.from_ndarray(deassociate_like_oiio(to_png8_pixels(frame))))
        return
    write_png_oiio(path, to_png_pixels(frame, bits), compression)


def mask_pixels(bits: NDArray[np.uint32]) -> NDArray[np.uint8]:
    """The QA mask (bit i: layer i valid; bit 31: covered) as RGBA8: layers 0-7 in red,
    8-15 in green, 16-23 in blue, alpha 255 where covered. Data, not colour."""
    out = np.empty((*bits.shape, 4), dtype=np.uint8)
    for c in range(3):
        out[..., c] = (bits >> np.uint32(8 * c)) & np.uint32(0xFF)
    out[..., 3] = np.where(bits >> np.uint32(31), 255, 0)
    return out


def write_mask_png(path: Path, bits: NDArray[np.uint32]) -> None:
    """mask.png (``ReportOptions.mask``), the bytes exactly: alpha is 0 or 255, so no writer
    de-associates anything."""
    pixels = mask_pixels(bits)
    fast = _fpng()
    if fast is not None:
        path.write_bytes(fast.from_ndarray(np.ascontiguousarray(pixels)))
    else:
        write_png_oiio(path, pixels, 6)


def write_png_oiio(
    path: Path, pixels: NDArray[np.uint8] | NDArray[np.uint16], compression: int
) -> None:
    """Quantised pixels through OIIO's libpng writer (sRGB-tagged) at a zlib level."""
    import OpenImageIO as oiio

    _write(
        path,
        pixels,
        oiio.UINT8 if pixels.dtype == np.uint8 else oiio.UINT16,
        {"png:compressionLevel": compression, "oiio:ColorSpace": "sRGB"},
    )


def write_animation(path: Path, stills: list[NDArray[np.uint8]], fps: float, fmt: str) -> None:
    """Every frame in one animated file: ``webp`` lossless (the PNG frames' pixels exactly),
    or ``gif`` (256 colours a frame, fully transparent where alpha is 0); looping, at
    ``fps`` (GIF counts in 10 ms steps)."""
    from PIL import Image

    images = [Image.fromarray(np.ascontiguousarray(s), "RGBA") for s in stills]
    duration = max(1, round(1000.0 / fps))
    options: dict[str, object] = {"save_all": True, "append_images": images[1:], "loop": 0}
    if fmt == "webp":
        options.update(lossless=True, quality=100, method=0, duration=duration)
    else:
        options.update(duration=max(10, round(duration / 10) * 10), disposal=2)
    images[0].save(path, format=fmt.upper(), **options)


def write_exr(path: Path, frame: F32, *, pixel_type: str = "half") -> None:
    import OpenImageIO as oiio

    _write(
        path,
        np.ascontiguousarray(frame, dtype=np.float32),
        oiio.HALF if pixel_type == "half" else oiio.FLOAT,
        {"compression": "zip", "oiio:ColorSpace": "lin_rec709"},
    )


def write_image(path: Path, frame: F32, fmt: str, output: Output, png_compression: int) -> None:
    """A frame (or a bake) as the scene's output asks: PNG at ``output.png_bits`` and
    ``png_compression``, or EXR of ``output.exr_type``."""
    if fmt == "png":
        write_png(path, frame, bits=output.png_bits, compression=png_compression)
    else:
        write_exr(path, frame, pixel_type=output.exr_type)


def read_image(path: Path) -> NDArray[np.float32]:
    """A file's pixels as float (for tests and QA), top row first."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OSError(f"cannot read {path}: {oiio.geterror()}")
    try:
        return np.asarray(inp.read_image("float"), dtype=np.float32)
    finally:
        inp.close()
