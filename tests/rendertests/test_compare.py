"""The comparison's arithmetic (renderer/compare.py), generated over metrics × regions ×
image kinds (PNG-like 8-bit values, EXR-like linear floats): tiny images, no GL."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from renderer.compare import compare_frame, region_mask
from schemas.expect import Expect, renderer_key

SIDE = 48
METRICS = ["abs", "flip", "psnr"]
REGIONS = ["covered", "all"]
KINDS = ["png", "exr"]
PRODUCT = list(itertools.product(METRICS, REGIONS, KINDS))
REF = {"0": {"asset": "0" * 64}}


def disk(shift: int = 0, colour: tuple[float, float, float] = (0.6, 0.3, 0.2)) -> np.ndarray:
    """A flat-coloured opaque disk on a transparent background (RGBA float32)."""
    y, x = np.mgrid[:SIDE, :SIDE]
    inside = (x - SIDE / 2 - shift) ** 2 + (y - SIDE / 2) ** 2 < (SIDE / 3) ** 2
    img = np.zeros((SIDE, SIDE, 4), np.float32)
    img[inside] = (*colour, 1.0)
    return img


def quantised(img: np.ndarray, kind: str) -> np.ndarray:
    return np.round(img * 255) / 255 if kind == "png" else img


def expect(metric: str, region: str, **over: float) -> Expect:
    return Expect.model_validate({"references": REF, "metric": metric, "region": region, **over})


@pytest.mark.parametrize(("metric", "region", "kind"), PRODUCT)
def test_identical_images_pass(metric: str, region: str, kind: str) -> None:
    img = quantised(disk(), kind)
    hdr = kind == "exr"
    got = compare_frame(0, img, img.copy(), expect(metric, region), reference="r", hdr=hdr)
    c = got.comparison
    assert c.verdict == "pass" and c.over_fail == 0 and c.max == 0
    assert c.mean == 0  # FLIP's mean of identical images is 0 too
    assert c.psnr is None  # identical: no finite PSNR
    assert c.pixels == (SIDE * SIDE if region == "all" else int(region_mask(img, "covered").sum()))
    assert got.diff.shape == (SIDE, SIDE, 3) and not got.diff.any()


@pytest.mark.parametrize(("metric", "region", "kind"), PRODUCT)
def test_a_painted_square_fails(metric: str, region: str, kind: str) -> None:
    new = quantised(disk(), kind)
    ref = new.copy()
    ref[18:30, 18:30, :3] = (0.0, 0.9, 0.9)  # 12×12 inside the disk's covered interior
    got = compare_frame(0, new, ref, expect(metric, region), reference="r", hdr=kind == "exr")
    c = got.comparison
    assert c.verdict == "fail", c
    if metric == "flip":  # FLIP is spatial: the square's neighbours differ too
        assert c.over_fail >= 144 // 2 and c.mean > 0
    else:
        assert c.over_fail == 144, c  # exactly the square's pixels
        assert c.share_over_fail == pytest.approx(144 / c.pixels)
        assert c.max == pytest.approx(0.7, abs=1e-6)  # |0.2 − 0.9|
    assert got.diff[18:30, 18:30].min() > 0 and got.diff[:5, :5].max() == 0


@pytest.mark.parametrize(("region", "kind"), list(itertools.product(REGIONS, KINDS)))
def test_one_step_noise_everywhere_passes_abs(region: str, kind: str) -> None:
    new = quantised(disk(), kind)
    noise = np.random.default_rng(7).choice([-1, 1], size=new.shape) / 255
    ref = np.clip(new + noise, 0, 1).astype(np.float32)
    c = compare_frame(0, new, ref, expect("abs", region), reference="r").comparison
    assert c.verdict == "pass" and c.over_fail == 0
    assert c.max == pytest.approx(1 / 255, abs=1e-6)
    assert c.psnr is not None and c.psnr > 40
    strict = compare_frame(0, new, ref, expect("abs", region, fail=0.001), reference="r")
    assert strict.comparison.verdict == "fail"  # the noise is there, under the default


@pytest.mark.parametrize("kind", KINDS)
def test_a_silhouette_one_pixel_off_passes_covered_only(kind: str) -> None:
    new, ref = quantised(disk(), kind), quantised(disk(shift=1), kind)
    covered = compare_frame(0, new, ref, expect("abs", "covered", fail_percent=0), reference="r")
    assert covered.comparison.verdict == "pass" and covered.comparison.over_fail == 0
    everything = compare_frame(0, new, ref, expect("abs", "all", fail_percent=0), reference="r")
    assert everything.comparison.verdict == "fail" and everything.comparison.over_fail > 0


def test_covered_ignores_the_references_alpha() -> None:
    new = disk()
    ref = new.copy()
    ref[..., 3] = 1.0  # an opaque reference: the region is still the new frame's coverage
    c = compare_frame(0, new, ref, expect("abs", "covered"), reference="r").comparison
    assert c.pixels == int(region_mask(new, "covered").sum()) < SIDE * SIDE
    assert c.verdict == "pass"


def test_warn_is_between_the_thresholds() -> None:
    new = disk()
    ref = new.copy()
    ref[18:30, 18:30, 0] += 0.01  # over warn 0.005, under fail 0.016
    c = compare_frame(0, new, ref, expect("abs", "all", warn=0.005), reference="r").comparison
    assert c.verdict == "warn" and c.over_warn == 144 and c.over_fail == 0


def test_psnr_floors() -> None:
    new = disk()
    ref = np.clip(new + 0.02, 0, 1).astype(np.float32)
    low = compare_frame(0, new, ref, expect("psnr", "all", fail=40), reference="r").comparison
    assert low.psnr is not None and low.psnr < 40 and low.verdict == "fail"
    ok = compare_frame(0, new, ref, expect("psnr", "all", fail=20, warn=60), reference="r")
    assert ok.comparison.verdict == "warn"


@pytest.mark.parametrize(
    ("gl", "key"),
    [
        ("llvmpipe (LLVM 15.0.6, 256 bits)", "llvmpipe"),
        ("softpipe", "softpipe"),
        ("NVIDIA H100 80GB HBM3/PCIe/SSE2", "nvidia"),
        ("AMD Radeon RX 7900 XTX (radeonsi, navi31, LLVM 15.0.7, DRM 3.54)", "amd"),
        ("Mesa Intel(R) UHD Graphics 630 (CFL GT2)", "intel"),
        ("Apple M2 Max", "apple"),
        ("Mali-G78 r0p0", "mali-g78-r0p0"),
    ],
)
def test_renderer_key(gl: str, key: str) -> None:
    assert renderer_key(gl) == key


@pytest.mark.parametrize("kind", KINDS)
def test_abs_figures_are_openimageios(kind: str) -> None:
    """``abs`` over every pixel gives ImageBufAlgo.compare's own nfail, nwarn, maxerror and
    PSNR (the definition the numpy pass follows)."""
    from renderer.compare import oiio_compare

    rng = np.random.default_rng(3)
    new = quantised(disk(), kind)
    ref = quantised(np.clip(new + rng.normal(0, 0.01, new.shape), 0, 1).astype(np.float32), kind)
    ref[18:30, 18:30, :3] = 0.9
    c = compare_frame(0, new, ref, expect("abs", "all", warn=0.008), reference="r").comparison
    oiio = oiio_compare(new, ref, 0.016, 0.008)
    assert (c.over_fail, c.over_warn) == (oiio.nfail, oiio.nwarn)
    assert c.max == pytest.approx(oiio.maxerror, abs=1e-6)
    assert c.psnr == pytest.approx(oiio.PSNR, abs=1e-4)
    assert c.p99 == pytest.approx(float(np.percentile(np.abs(new - ref).max(-1), 99)), abs=1e-6)


@pytest.mark.parametrize(("metric", "region"), list(itertools.product(METRICS, REGIONS)))
def test_8_bit_codes_give_the_float_figures(metric: str, region: str) -> None:
    """PNGs are compared on their uint8 codes (no float copies): the same figures."""
    rng = np.random.default_rng(5)
    new = quantised(disk(), "png")
    ref = quantised(np.clip(new + rng.normal(0, 0.02, new.shape), 0, 1), "png")
    ref[18:30, 18:30, :3] = 230 / 255
    e = expect(metric, region)
    as_float = compare_frame(0, new, ref.astype(np.float32), e, reference="r")
    codes = [np.round(x * 255).astype(np.uint8) for x in (new, ref)]
    as_codes = compare_frame(0, codes[0], codes[1], e, reference="r")
    a, b = as_float.comparison.model_dump(), as_codes.comparison.model_dump()
    for key, value in a.items():
        if isinstance(value, float):
            assert value == pytest.approx(b[key], rel=1e-5, abs=1e-6), key
        else:
            assert value == b[key], key
    assert np.abs(as_float.diff.astype(int) - as_codes.diff.astype(int)).max() <= 1
