"""Render tests (DESIGN §25): what a job expects of its frames (``expect``: references, a
metric, thresholds, a region) and what the comparison found (``Comparison``).

``expect`` is like ``labels``: not render input, so it is outside the result key and a cached
render is compared again, never re-rendered."""

from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from schemas.base import AssetId, Strict, fail
from schemas.names import KeysBounded

Metric = Literal["abs", "flip", "psnr"]
Region = Literal["covered", "all"]
Verdict = Literal["pass", "warn", "fail"]

# Blender's render tests: 0.016 per pixel, 1 % of pixels (abs); FLIP's usual bounds
DEFAULT_FAIL: dict[str, float] = {"abs": 0.016, "flip": 0.15, "psnr": 40.0}
DEFAULT_WARN: dict[str, float | None] = {"abs": None, "flip": 0.05, "psnr": None}
DEFAULT_PERCENT = 1.0
PSNR_MAX_DB = 200.0
MAX_REFERENCES = 1000

Threshold = Annotated[float, Field(gt=0, le=PSNR_MAX_DB, allow_inf_nan=False)]
Percent = Annotated[float, Field(ge=0, le=100, allow_inf_nan=False)]
FrameKey = Annotated[str, Field(pattern=r"^(0|[1-9][0-9]{0,5})$")]


class Reference(Strict):
    """An approved frame: an uploaded PNG or EXR of the frame's size. A PNG is compared with
    the job's ``frame_NNNN.png``, an EXR with its ``frame_NNNN.exr``."""

    asset: AssetId


class Expect(Strict):
    """What the frames must match (DESIGN §25). ``fail`` / ``warn`` are per-pixel thresholds in
    the metric's unit — ``abs``: the largest channel difference in [0, 1] (default fail
    0.016, no warn); ``flip``: FLIP's per-pixel value in [0, 1] (default fail 0.15, warn
    0.05); ``psnr``: dB floors for the whole frame (default fail 40, no warn; the ``_percent``
    fields are refused). ``fail_percent`` / ``warn_percent`` are the percent (0–100) of the
    compared pixels allowed over them (default 1). ``region``: ``covered`` — the pixels the
    new frame covers, less a one-pixel band around its silhouette, whatever the reference's
    alpha; ``all`` — every pixel."""

    references: Annotated[
        dict[FrameKey, Reference],
        Field(min_length=1, max_length=MAX_REFERENCES),
        KeysBounded(),
    ] = Field(description='per frame index ("0", "1", …): its approved image')
    metric: Metric = "abs"
    fail: Threshold | None = None
    fail_percent: Percent | None = None
    warn: Threshold | None = None
    warn_percent: Percent | None = None
    region: Region = "covered"

    @model_validator(mode="after")
    def _ranges(self) -> Expect:
        if self.metric == "psnr":
            for name in ("fail_percent", "warn_percent"):
                if getattr(self, name) is not None:
                    raise fail("psnr bounds the whole frame: it takes no share of pixels", name)
            if self.warn is not None and self.warn < self.fail_at():
                raise fail("a psnr warn floor must be at least the fail floor", "warn")
            return self
        for name in ("fail", "warn"):
            value = getattr(self, name)
            if value is not None and value > 1:
                raise fail(f"{self.metric} thresholds are per-pixel values in (0, 1]", name)
        warn = self.warn_at()
        if warn is not None and warn > self.fail_at():
            raise fail("the warn threshold must not exceed the fail threshold", "warn")
        return self

    def fail_at(self) -> float:
        return self.fail if self.fail is not None else DEFAULT_FAIL[self.metric]

    def warn_at(self) -> float | None:
        return self.warn if self.warn is not None else DEFAULT_WARN[self.metric]

    def fail_share(self) -> float:
        """The fraction (0–1) of compared pixels allowed over ``fail``."""
        p = self.fail_percent if self.fail_percent is not None else DEFAULT_PERCENT
        return p / 100

    def warn_share(self) -> float:
        p = self.warn_percent if self.warn_percent is not None else DEFAULT_PERCENT
        return p / 100

    def frames(self) -> list[int]:
        return sorted(int(k) for k in self.references)


class FrameComparison(BaseModel):
    """One frame against its reference. ``mean`` / ``max`` / ``p99`` are the metric's
    per-pixel values over the compared pixels (``abs`` and ``psnr``: the largest channel
    difference; ``flip``: FLIP's value). ``psnr`` is OpenImageIO's definition,
    20·log10(1 / RMS) with the RMS over every channel of the compared pixels (null: the
    images are identical there)."""

    frame: int = Field(ge=0)
    reference: str = Field(description="the reference's asset id (or file, for texgen test)")
    pixels: int = Field(ge=0, description="pixels compared (the region)")
    mean: float
    max: float
    p99: float
    over_warn: int = Field(ge=0)
    over_fail: int = Field(ge=0)
    share_over_warn: float = Field(ge=0, le=1)
    share_over_fail: float = Field(ge=0, le=1, description="over_fail / pixels, a fraction")
    psnr: float | None
    verdict: Verdict
    diff: str | None = Field(None, description="diff_NNNN.png: FLIP's error map, or |a − b| × 16")


class Comparison(BaseModel):
    """The job's frames against ``expect.references``: the worst frame's verdict overall. A
    ``fail`` is a succeeded job (the render worked; the frames do not match)."""

    verdict: Verdict
    metric: Metric
    region: Region
    fail: float
    fail_percent: float | None
    warn: float | None
    warn_percent: float | None
    frames: list[FrameComparison]


def overall(verdicts: list[str]) -> Verdict:
    """The worst of the frames' verdicts (no frame: pass)."""
    for v in ("fail", "warn"):
        if v in verdicts:
            return v
    return "pass"


KNOWN_RENDERERS = ("llvmpipe", "softpipe", "nvidia", "amd", "intel", "apple")
_RENDERER_HINTS = (
    ("llvmpipe", "llvmpipe"),
    ("softpipe", "softpipe"),
    ("nvidia", "nvidia"),
    ("geforce", "nvidia"),
    ("quadro", "nvidia"),
    ("amd", "amd"),
    ("radeon", "amd"),
    ("intel", "intel"),
    ("apple", "apple"),
)


def renderer_key(gl_renderer: str | None) -> str | None:
    """The renderer key (DESIGN §25) of a GL renderer string: ``llvmpipe``, ``softpipe``,
    ``nvidia``, ``amd``, ``intel``, ``apple``, else a slug of the string (lower case, runs of
    other characters as one ``-``, at most 40 characters). Per-renderer references live in
    ``<case>@<key>/``."""
    if not gl_renderer:
        return None
    low = gl_renderer.lower()
    for hint, key in _RENDERER_HINTS:
        if hint in low:
            return key
    slug = re.sub(r"[^a-z0-9]+", "-", low).strip("-")[:40].strip("-")
    return slug or None
