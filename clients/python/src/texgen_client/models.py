"""Typed views of what the service sends (written by hand; a test checks every field
against the service's OpenAPI document, so a renamed or retyped field fails there).

Each model keeps the JSON it was made from as ``raw``: a field the service adds later is
still there to read. ``JSON_NAMES`` maps a Python name to its JSON name where they differ."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

JSON_NAMES = {"self_": "self", "in_": "in"}
TERMINAL = ("succeeded", "failed", "cancelled")


@dataclass(frozen=True)
class ErrorDetail:
    """One bad field: a JSON pointer into the request (or a parameter's name) and why."""

    pointer: str
    message: str
    in_: str = "body"

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ErrorDetail:
        return cls(str(d.get("pointer", "")), str(d.get("message", "")), str(d.get("in", "body")))


@dataclass(frozen=True)
class Progress:
    frames_done: int
    frames_total: int

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Progress:
        return cls(int(d.get("frames_done", 0)), int(d.get("frames_total", 0)))


@dataclass(frozen=True)
class JobError:
    """Why a job failed: ``kind`` is invalid, render, crashed, timeout or store."""

    kind: str
    message: str
    errors: list[ErrorDetail] = field(default_factory=list)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> JobError:
        errors = [ErrorDetail.from_dict(e) for e in d.get("errors") or []]
        return cls(str(d["kind"]), str(d["message"]), errors)


@dataclass(frozen=True)
class JobLinks:
    """Paths of a job's resources; the outputs exist once the job has succeeded."""

    self_: str
    events: str
    frames: list[str] = field(default_factory=list)
    animations: list[str] = field(default_factory=list)
    bakes: list[str] = field(default_factory=list)
    texcoords: str | None = None
    report: str | None = None
    mask: str | None = None
    scene: str | None = None
    usd: str | None = None
    diffs: list[str] = field(default_factory=list)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> JobLinks:
        return cls(
            self_=d["self"],
            events=d["events"],
            frames=list(d.get("frames") or []),
            animations=list(d.get("animations") or []),
            bakes=list(d.get("bakes") or []),
            texcoords=d.get("texcoords"),
            report=d.get("report"),
            mask=d.get("mask"),
            scene=d.get("scene"),
            usd=d.get("usd"),
            diffs=list(d.get("diffs") or []),
        )

    def outputs(self) -> list[str]:
        """Every output file the job links: frames, animations, bakes, the render test's
        diff images, the glTF and USD scenes, the mask, the coordinates and the report."""
        single = [self.scene, self.usd, self.mask, self.texcoords, self.report]
        return [
            *self.frames, *self.animations, *self.bakes, *self.diffs, *(u for u in single if u)
        ]  # fmt: skip


@dataclass(frozen=True)
class FrameComparison:
    """One frame of a render test against its reference (``expect`` on the scene): the
    metric's per-pixel mean / max / p99 over the compared pixels, the pixels over the warn
    and fail thresholds, PSNR (None: identical) and the frame's verdict."""

    frame: int
    reference: str
    pixels: int
    mean: float
    max: float
    p99: float
    over_warn: int
    over_fail: int
    share_over_warn: float
    share_over_fail: float
    psnr: float | None
    verdict: str
    diff: str | None = None

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FrameComparison:
        psnr = d.get("psnr")
        return cls(
            frame=int(d["frame"]),
            reference=str(d["reference"]),
            pixels=int(d["pixels"]),
            mean=float(d["mean"]),
            max=float(d["max"]),
            p99=float(d["p99"]),
            over_warn=int(d["over_warn"]),
            over_fail=int(d["over_fail"]),
            share_over_warn=float(d["share_over_warn"]),
            share_over_fail=float(d["share_over_fail"]),
            psnr=None if psnr is None else float(psnr),
            verdict=str(d["verdict"]),
            diff=d.get("diff"),
        )


@dataclass(frozen=True)
class Comparison:
    """A render test's result: ``verdict`` is the worst frame's (pass, warn or fail — a
    fail is a succeeded job whose frames do not match), with the thresholds it used."""

    verdict: str
    metric: str
    region: str
    fail: float
    frames: list[FrameComparison]
    fail_percent: float | None = None
    warn: float | None = None
    warn_percent: float | None = None

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Comparison:
        def opt(name: str) -> float | None:
            v = d.get(name)
            return None if v is None else float(v)

        return cls(
            verdict=str(d["verdict"]),
            metric=str(d["metric"]),
            region=str(d["region"]),
            fail=float(d["fail"]),
            frames=[FrameComparison.from_dict(f) for f in d.get("frames") or []],
            fail_percent=opt("fail_percent"),
            warn=opt("warn"),
            warn_percent=opt("warn_percent"),
        )


@dataclass(frozen=True)
class Job:
    """A job resource as ``GET /v1/jobs/{id}`` answers it."""

    id: str
    status: str
    progress: Progress
    attempts: int
    created_at: str
    links: JobLinks
    started_at: str | None = None
    finished_at: str | None = None
    timings: dict[str, float] = field(default_factory=dict)
    work: dict[str, Any] = field(default_factory=dict)
    qa: list[dict[str, Any]] = field(default_factory=list)
    accuracy: dict[str, Any] | None = None
    error: JobError | None = None
    cached_from: str | None = None
    comparison: Comparison | None = None
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Job:
        return cls(
            id=d["id"],
            status=d["status"],
            progress=Progress.from_dict(d.get("progress") or {}),
            attempts=int(d.get("attempts", 0)),
            created_at=d["created_at"],
            links=JobLinks.from_dict(d["links"]),
            started_at=d.get("started_at"),
            finished_at=d.get("finished_at"),
            timings=dict(d.get("timings") or {}),
            work=dict(d.get("work") or {}),
            qa=list(d.get("qa") or []),
            accuracy=d.get("accuracy"),
            error=JobError.from_dict(d["error"]) if d.get("error") else None,
            cached_from=d.get("cached_from"),
            comparison=Comparison.from_dict(d["comparison"]) if d.get("comparison") else None,
            raw=d,
        )

    @property
    def done(self) -> bool:
        """The job is in a final state: succeeded, failed or cancelled."""
        return self.status in TERMINAL

    def describe(self) -> str:
        """One line a user reads: how the job ended (or where it is)."""
        files = len(self.links.frames)
        if self.status == "succeeded" and self.cached_from:
            return (
                f"job {self.id} succeeded: answered from the cache (the results of job"
                f" {self.cached_from}, nothing rendered), {files} frame file(s)"
            )
        if self.status == "succeeded":
            return f"job {self.id} succeeded in {self.attempts} attempt(s): {files} frame file(s)"
        if self.error is not None:
            return f"job {self.id} {self.status}: {self.error.message}"
        return f"job {self.id} {self.status}"


@dataclass(frozen=True)
class JobPage:
    """One page of ``GET /v1/jobs`` (``Client.jobs.list`` walks them all)."""

    items: list[Job]
    next_cursor: str | None

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> JobPage:
        return cls([Job.from_dict(j) for j in d["items"]], d.get("next_cursor"))


@dataclass(frozen=True)
class SweepValue:
    pointer: str
    value: Any


@dataclass(frozen=True)
class SweepCell:
    index: int
    values: list[SweepValue]
    label: str
    job: Job | None = None


@dataclass(frozen=True)
class SweepLinks:
    self_: str
    sheet: str | None = None


@dataclass(frozen=True)
class Sweep:
    """A sweep: one job per combination of the varied values, and a contact sheet."""

    id: str
    status: str
    created_at: str
    columns: int
    cells: list[SweepCell]
    links: SweepLinks
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Sweep:
        cells = [
            SweepCell(
                index=int(c["index"]),
                values=[SweepValue(v["pointer"], v.get("value")) for v in c["values"]],
                label=str(c["label"]),
                job=Job.from_dict(c["job"]) if c.get("job") else None,
            )
            for c in d["cells"]
        ]
        links = SweepLinks(d["links"]["self"], d["links"].get("sheet"))
        return cls(d["id"], d["status"], d["created_at"], int(d["columns"]), cells, links, d)


@dataclass(frozen=True)
class Asset:
    """An uploaded mesh or image, named by the sha256 of its bytes."""

    id: str
    size: int
    media_type: str
    kind: str
    format: str | None = None

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Asset:
        return cls(d["id"], int(d["size"]), d["media_type"], d["kind"], d.get("format"))


@dataclass(frozen=True)
class Download:
    """What ``download`` did: the files it wrote, and those it skipped because the local
    copy already had the server's sha256 (its ETag)."""

    written: list[Path]
    skipped: list[Path]


@dataclass(frozen=True)
class BatchResult:
    """One scene of a batch: its index in the input, its final job (None when it was
    refused) and the error (None when it succeeded: a refusal's ``ProblemError``, a failed
    job's ``JobFailedError``, or what else went wrong)."""

    index: int
    job: Job | None
    error: BaseException | None

    @property
    def ok(self) -> bool:
        return self.error is None and self.job is not None and self.job.status == "succeeded"


@dataclass(frozen=True)
class Event:
    """One Server-Sent Event of a job: ``event`` (queued, running, progress or a final
    state), its ``data`` object and its sequence ``id``."""

    event: str
    data: dict[str, Any]
    id: str | None


# the models checked against the service's schema components of the same name
SCHEMA_MODELS = {
    "Job": Job,
    "JobLinks": JobLinks,
    "JobError": JobError,
    "Progress": Progress,
    "ProblemDetail": ErrorDetail,
    "JobPage": JobPage,
    "Sweep": Sweep,
    "SweepCell": SweepCell,
    "SweepValue": SweepValue,
    "SweepLinks": SweepLinks,
    "Asset": Asset,
    "Comparison": Comparison,
    "FrameComparison": FrameComparison,
}
