"""Render tests (DESIGN §25): a new frame against its approved reference — pure functions of
numpy arrays (top row first, channels last, float in [0, 1] for PNG, linear for EXR) and
OpenImageIO; no GL. The service's worker and ``texgen test`` both call ``compare_frame``.

- ``abs``: OpenImageIO's ``ImageBufAlgo.compare`` definitions — a pixel's value is its
  largest channel difference; ``over_fail`` / ``over_warn`` / ``max`` are its ``nfail`` /
  ``nwarn`` / ``maxerror`` over the region. Computed here with numpy in one pass over the
  difference (OIIO's call costs a copy of both images into ImageBufs, and a masked copy, ≈ 4×
  at 1024²); tests/rendertests check the figures equal OIIO's on every image they compare.
- ``flip``: NVIDIA FLIP (``flip-evaluator``) on the RGB, LDR for a PNG, HDR for an EXR.
- ``psnr``: the ``abs`` values, judged by the whole frame's PSNR against dB floors.
PSNR is OpenImageIO's: 20·log10(1 / RMS), the RMS over every channel of the region's pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from schemas.expect import Expect, FrameComparison, Verdict

F32 = NDArray[np.float32]
DIFF_GAIN = 16  # diff_NNNN.png of abs / psnr: |a − b| × 16
P99 = 99.0


class CompareError(ValueError):
    """The two images cannot be compared (sizes differ, or a file does not decode)."""


def read_pixels(path: Path | str, *, native: bool = False) -> Any:
    """A PNG's or EXR's pixels (h, w, c), top row first: float32, or with ``native`` an
    8-bit file's uint8 codes (``compare_frame`` works on those directly, 4× less memory)."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise CompareError(f"cannot read {path}: {oiio.geterror()}")
    try:
        if native and inp.spec().format == oiio.UINT8:
            return np.asarray(inp.read_image("uint8"), dtype=np.uint8)
        return np.asarray(inp.read_image("float"), dtype=np.float32)
    finally:
        inp.close()


def decode_pixels(data: bytes, suffix: str) -> Any:
    """An image's bytes (an uploaded reference) as float32 pixels."""
    import tempfile

    with tempfile.NamedTemporaryFile(suffix=suffix) as f:
        f.write(data)
        f.flush()
        return read_pixels(f.name, native=True)


def read_pair(new: Path, ref: Path | bytes, suffix: str = ".png") -> tuple[Any, Any]:
    """The new frame and its reference (a file, or an upload's bytes), decoded at once on
    two threads (OIIO decodes without the GIL): 8-bit codes where the files are 8-bit."""
    from concurrent.futures import ThreadPoolExecutor

    def reference() -> Any:
        if isinstance(ref, bytes):
            return decode_pixels(ref, suffix)
        return read_pixels(ref, native=True)

    with ThreadPoolExecutor(1) as pool:
        other = pool.submit(reference)
        mine = read_pixels(new, native=True)
        return mine, other.result()


def image_size(data: bytes, suffix: str) -> tuple[int, int]:
    """(width, height) of an image's bytes, from its header."""
    import tempfile

    import OpenImageIO as oiio

    with tempfile.NamedTemporaryFile(suffix=suffix) as f:
        f.write(data)
        f.flush()
        inp = oiio.ImageInput.open(f.name)
        if inp is None:
            raise CompareError(f"not an image: {oiio.geterror()}")
        spec = inp.spec()
        inp.close()
    return spec.width, spec.height


def coverage(frame: F32, background: tuple[float, float, float, float]) -> NDArray[np.bool_]:
    """The pixels the frame covers: where its alpha is above the background's (a transparent
    background, the default), else — an opaque background — where it differs from it."""
    scale = 255.0 if frame.dtype == np.uint8 else 1.0  # 8-bit codes, or values in [0, 1]
    if frame.shape[-1] >= 4 and background[3] < 1:
        return np.asarray(frame[..., 3] > (background[3] * 255 + 0.5) * scale / 255)
    bg = np.asarray(background[: min(3, frame.shape[-1])], dtype=np.float32) * scale
    far = np.abs(frame[..., : len(bg)].astype(np.float32) - bg).max(axis=-1)
    return np.asarray(far > 0.5 * scale / 255)


def region_mask(
    frame: F32, region: str, background: tuple[float, float, float, float] = (0, 0, 0, 0)
) -> NDArray[np.bool_]:
    """The pixels compared: ``all``, or ``covered`` — the new frame's coverage less a
    one-pixel band inside its silhouette (an eroded mask), whatever the reference's alpha."""
    if region == "all":
        return np.ones(frame.shape[:2], dtype=bool)
    covered = coverage(frame, background)
    # eroded by a 3×3 square (outside the image counts as uncovered): a pixel stays when it
    # and its 8 neighbours are covered
    rows = np.zeros_like(covered)
    rows[1:-1] = covered[1:-1] & covered[:-2] & covered[2:]
    out = np.zeros_like(covered)
    out[:, 1:-1] = rows[:, 1:-1] & rows[:, :-2] & rows[:, 2:]
    return out


@dataclass(frozen=True)
class FrameResult:
    comparison: FrameComparison
    diff: NDArray[np.uint8]  # (h, w, 3) sRGB-free visualisation, written as diff_NNNN.png


STEPS_16 = np.minimum(np.arange(256) * DIFF_GAIN, 255).astype(np.uint8)
SQUARES = (np.arange(256, dtype=np.uint32) ** 2).astype(np.uint16)


def _channels(new: Any, ref: Any) -> tuple[Any, Any, float]:
    """The two images on their common channels, and the unit of one code: both 8-bit stay
    uint8 (a code is 1/255), else both float32 (1)."""
    if new.shape[:2] != ref.shape[:2]:
        raise CompareError(
            f"the reference is {ref.shape[1]}×{ref.shape[0]}, the frame {new.shape[1]}×"
            f"{new.shape[0]}"
        )
    c = min(new.shape[-1], ref.shape[-1])
    new, ref = new[..., :c], ref[..., :c]
    if new.dtype == np.uint8 and ref.dtype == np.uint8:
        return new, ref, 1 / 255
    as_float = [x.astype(np.float32) / 255 if x.dtype == np.uint8 else x for x in (new, ref)]
    return as_float[0].astype(np.float32, copy=False), as_float[1].astype(np.float32), 1.0


def _difference(new: Any, ref: Any) -> Any:
    """|new − ref| per channel, in the images' own type (uint8 without overflow)."""
    if new.dtype == np.uint8:
        d = np.maximum(new, ref)
        d -= np.minimum(new, ref)
        return d
    return np.abs(new - ref)


def oiio_compare(new: F32, ref: F32, fail: float, warn: float) -> Any:
    """OpenImageIO's own ``ImageBufAlgo.compare`` of two whole images (the definition the
    ``abs`` figures follow; the tests compare them)."""
    import OpenImageIO as oiio

    return oiio.ImageBufAlgo.compare(oiio.ImageBuf(new), oiio.ImageBuf(ref), fail, warn)


def _largest(d: F32) -> F32:
    """Each pixel's largest channel value (faster than ``max(axis=-1)`` over 3–4 channels)."""
    out = d[..., 0].copy()
    for i in range(1, d.shape[-1]):
        np.maximum(out, d[..., i], out=out)
    return out


def _psnr(d: Any, mask: NDArray[np.bool_], everything: bool, unit: float) -> float | None:
    """OpenImageIO's PSNR over the region: 20·log10(1 / RMS), the RMS over every channel of
    its pixels; None where identical. 8-bit differences by their histogram."""
    if d.dtype == np.uint8:
        sq = SQUARES[d]  # uint16 per channel, by table
        per = sq[..., 0].astype(np.uint32)
        for i in range(1, d.shape[-1]):
            per += sq[..., i]
        n8 = (per.size if everything else int(np.count_nonzero(mask))) * d.shape[-1]
        if n8 == 0:
            return None
        sum8 = per.sum(dtype=np.uint64) if everything else per[mask].sum(dtype=np.uint64)
        rms8 = math.sqrt(float(sum8) / n8) * unit
        return None if rms8 == 0 else 20 * math.log10(1 / rms8)
    squares = np.einsum("ijk,ijk->ij", d, d)  # per pixel, over its channels
    n = (squares.size if everything else int(np.count_nonzero(mask))) * d.shape[-1]
    if n == 0:
        return None
    total = float(
        squares.sum(dtype=np.float64) if everything else squares[mask].sum(dtype=np.float64)
    )
    rms = math.sqrt(total / n)
    return None if rms == 0 else 20 * math.log10(1 / rms)


def _flip(new: F32, ref: F32, hdr: bool) -> F32:
    import flip_evaluator as flip

    a = np.ascontiguousarray(np.clip(ref[..., :3], 0, None if hdr else 1), dtype=np.float32)
    b = np.ascontiguousarray(np.clip(new[..., :3], 0, None if hdr else 1), dtype=np.float32)
    if a.shape[-1] == 1:
        a, b = np.repeat(a, 3, -1), np.repeat(b, 3, -1)
    err, _, _ = flip.evaluate(a, b, "HDR" if hdr else "LDR", applyMagma=False)
    return np.asarray(err[..., 0], dtype=np.float32)


def _p99(values: F32) -> float:
    """The 99th percentile (numpy's linear interpolation), by partition rather than a sort."""
    flat = values.reshape(-1)
    pos = (flat.size - 1) * P99 / 100
    lo = math.floor(pos)
    hi = min(lo + 1, flat.size - 1)
    part = np.partition(flat, (lo, hi))
    return float(part[lo] + (part[hi] - part[lo]) * (pos - lo))


def _verdict(expect: Expect, share_fail: float, share_warn: float, psnr: float | None) -> Verdict:
    if expect.metric == "psnr":
        db = math.inf if psnr is None else psnr
        warn = expect.warn_at()
        if db < expect.fail_at():
            return "fail"
        return "warn" if warn is not None and db < warn else "pass"
    if share_fail > expect.fail_share():
        return "fail"
    if expect.warn_at() is not None and share_warn > expect.warn_share():
        return "warn"
    return "pass"


def compare_frame(
    frame: int,
    new: F32,
    ref: F32,
    expect: Expect,
    *,
    reference: str,
    hdr: bool = False,
    background: tuple[float, float, float, float] = (0, 0, 0, 0),
) -> FrameResult:
    """Compare a new frame with its reference under ``expect`` (metric, thresholds, region)."""
    new, ref, unit = _channels(new, ref)
    mask = region_mask(new, expect.region, background)
    everything = expect.region == "all"
    pixels = int(mask.size if everything else np.count_nonzero(mask))
    fail, warn = expect.fail_at(), expect.warn_at()
    d = _difference(new, ref)
    if expect.metric == "flip":
        values = _flip(new * np.float32(unit), ref * np.float32(unit), hdr)
        over_fail = int((values[mask] > fail).sum())
        over_warn = int((values[mask] > warn).sum()) if warn is not None else 0
        peak = float(values[mask].max()) if pixels else 0.0
        diff = np.repeat((np.clip(values, 0, 1) * 255 + 0.5).astype(np.uint8)[..., None], 3, -1)
    else:
        values = _largest(d)
        if expect.metric == "psnr":  # whole-frame floors; per-pixel counts at one step
            fail, warn = 1 / 255, None
        inside = values if everything else values[mask]
        over_fail = int(np.count_nonzero(inside > fail / unit))
        over_warn = int(np.count_nonzero(inside > warn / unit)) if warn is not None else 0
        peak = float(inside.max()) * unit if pixels else 0.0
        gain = d[..., :3] if d.shape[-1] >= 3 else np.repeat(d[..., :1], 3, -1)
        if d.dtype == np.uint8:
            diff = STEPS_16[gain]
        else:
            scaled = np.multiply(gain, DIFF_GAIN * 255, dtype=np.float32)
            np.minimum(scaled, 255, out=scaled)
            diff = scaled.astype(np.uint8)  # truncated: a difference under 1/16 step shows 0
    inside = values if everything else values[mask]
    scale = unit if expect.metric != "flip" else 1.0
    psnr = _psnr(d, mask, everything, unit)
    share_fail = over_fail / pixels if pixels else 0.0
    share_warn = over_warn / pixels if pixels else 0.0
    return FrameResult(
        FrameComparison(
            frame=frame,
            reference=reference,
            pixels=pixels,
            mean=float(inside.mean()) * scale if pixels else 0.0,
            max=peak,
            p99=_p99(inside) * scale if pixels else 0.0,
            over_warn=over_warn,
            over_fail=over_fail,
            share_over_warn=share_warn,
            share_over_fail=share_fail,
            psnr=psnr,
            verdict=_verdict(expect, share_fail, share_warn, psnr),
        ),
        np.ascontiguousarray(diff),
    )


def write_diff(path: Path, diff: NDArray[np.uint8]) -> None:
    """diff_NNNN.png: the comparison's picture, 8-bit RGB (fpng where it is installed, as
    the frames at level 1: renderer.encode)."""
    import OpenImageIO as oiio

    from renderer.encode import _fpng

    fast = _fpng()
    if fast is not None:
        path.write_bytes(fast.from_ndarray(np.ascontiguousarray(diff)))
        return

    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise OSError(oiio.geterror())
    spec = oiio.ImageSpec(diff.shape[1], diff.shape[0], 3, "uint8")
    spec.attribute("png:compressionLevel", 1)  # a diff is looked at once: speed over size
    out.open(str(path), spec)
    out.write_image(diff)
    out.close()
