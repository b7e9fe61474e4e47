"""Models of the service's responses: jobs, problems (RFC 9457), assets, workers."""

from __future__ import annotations

from enum import StrEnum
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from schemas.expect import Comparison


class JobStatus(StrEnum):
    """Where a job is in its life. The last three are terminal: a job never leaves them."""

    queued = "queued"
    """Accepted and waiting for a worker (also after a worker died and the job is retried)."""
    running = "running"
    """A worker is rendering it."""
    succeeded = "succeeded"
    """Every frame and the coordinates are written and downloadable."""
    failed = "failed"
    """It cannot succeed: bad input found while loading, or its attempts are used up."""
    cancelled = "cancelled"
    """Cancelled (``POST /v1/jobs/{id}/cancel``) before it finished."""

    @property
    def terminal(self) -> bool:
        return self in (JobStatus.succeeded, JobStatus.failed, JobStatus.cancelled)


class Progress(BaseModel):
    frames_done: int = Field(ge=0)
    frames_total: int = Field(ge=0)


class ProblemDetail(BaseModel):
    """One bad field: where (a JSON pointer into the request body, or the name of a query,
    path or header parameter when ``in`` says so) and why."""

    pointer: str
    message: str
    in_: Literal["body", "query", "path", "header"] = Field("body", alias="in")

    model_config = ConfigDict(populate_by_name=True)


class Problem(BaseModel):
    """An error response, ``application/problem+json`` (RFC 9457)."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str | None = None
    instance: str | None = None
    errors: list[ProblemDetail] | None = None
    job_id: str | None = None
    quota: str | None = Field(
        None, description="the quota a 429 `…quota-exceeded` problem is about (DESIGN §18)"
    )


class JobError(BaseModel):
    """Why a job failed: ``kind`` is ``invalid`` (its input; ``errors`` name the fields),
    ``render`` (an error while rendering), ``crashed`` (its worker died on every attempt) or
    ``timeout`` (over the time limit on every attempt), ``store`` (the result or asset store
    failed under every attempt), ``storage`` (the disk was full under every attempt) or
    ``memory`` (its worker passed ``TEXGEN_WORKER_MEMORY_MB``: not retried; DESIGN §28)."""

    kind: Literal["invalid", "render", "crashed", "timeout", "store", "storage", "memory"]
    message: str
    errors: list[ProblemDetail] | None = None


class JobLinks(BaseModel):
    self_: str = Field(alias="self")
    events: str
    frames: list[str] = Field(default_factory=list)
    animations: list[str] = Field(
        default_factory=list, description="frames.webp / frames.gif, when output.formats asks"
    )
    texcoords: str | None = None
    report: str | None = None
    mask: str | None = Field(None, description="mask.png, when the scene asked for report.mask")
    scene: str | None = Field(None, description="scene.glb, when output.formats asks for glb")
    usd: str | None = Field(
        None, description="scene.usdz, when output.formats asks for usdz (DESIGN §26)"
    )
    bakes: list[str] = Field(
        default_factory=list, description="bake_layer{i}.png|exr, one per output.bake entry"
    )
    diffs: list[str] = Field(
        default_factory=list,
        description="diff_NNNN.png, one per frame compared with expect.references (DESIGN §25)",
    )

    model_config = ConfigDict(populate_by_name=True)


class Job(BaseModel):
    """A job resource (DESIGN §5)."""

    id: str = Field(pattern=r"^[A-Za-z0-9_-]{1,64}$")
    status: JobStatus
    progress: Progress
    attempts: int = Field(ge=0)
    created_at: str
    started_at: str | None = None
    finished_at: str | None = None
    timings: dict[str, float] = Field(
        default_factory=dict,
        description="milliseconds per phase: queued, load, compile, upload, render, readback, "
        "encode, qa, texcoords, total",
    )
    work: dict[str, Any] = Field(default_factory=dict)
    qa: list[dict[str, Any]] = Field(default_factory=list)
    accuracy: dict[str, Any] | None = Field(
        None,
        description='error against the reference, if asked ("report": {"accuracy": true})',
    )
    comparison: Comparison | None = Field(
        None, description="the frames against expect.references (DESIGN §25), once compared"
    )
    error: JobError | None = None
    cached_from: str | None = Field(
        None,
        description="answered from this earlier job's files: the same scene had succeeded, so"
        " nothing was rendered (work.frames_rendered = 0)",
    )
    links: JobLinks


class Asset(BaseModel):
    """An uploaded mesh or image, named by the sha256 of its bytes."""

    id: str = Field(pattern=r"^[0-9a-f]{64}$")
    size: int = Field(ge=0)
    media_type: str
    format: str | None = Field(None, description="mesh format; null for an image")
    kind: Literal["mesh", "image", "other"] = Field(
        description="what the bytes are: a mesh (a format was given), an image (PNG, JPEG or"
        " OpenEXR magic bytes), or other (kept as given; a scene naming it is refused if its"
        " bytes do not decode)"
    )


WorkerState = Literal["starting", "idle", "busy", "dead", "stopped"]


class WorkerGL(BaseModel):
    """What a worker's GL context can make, as it reported at start."""

    max_texture_size: int = Field(description="GL_MAX_TEXTURE_SIZE")
    max_renderbuffer_size: int = Field(description="GL_MAX_RENDERBUFFER_SIZE")
    max_samples: int = Field(description="GL_MAX_SAMPLES")


class GLLimits(WorkerGL):
    """What a scene must fit at submit (DESIGN §28): the smallest of the workers' reports
    (``source`` workers) or, before any, the settings' ``gl_max_*`` (``source`` settings; by
    default llvmpipe's); and the memory a framebuffer may take in a worker."""

    memory_budget_mb: int = Field(
        description="a scene's estimated worker memory at most: worker_memory_mb, else"
        " gl_memory_budget_mb (the rule: service/jobs/fit.py)"
    )
    max_attachment_mb: int = Field(
        description="one framebuffer attachment at most (llvmpipe: 2 GiB; no GL query tells"
        " it: the setting gl_max_attachment_mb)"
    )
    source: Literal["workers", "settings"]


class Worker(BaseModel):
    index: int
    pid: int | None
    state: WorkerState
    gl_renderer: str | None
    renderer_key: str | None = Field(
        None,
        description="the GL renderer's key (DESIGN §25: llvmpipe, softpipe, nvidia, amd, intel,"
        " apple, else a slug of gl_renderer): the per-renderer references texgen test picks",
    )
    job: str | None
    restarts: int
    error: str | None = Field(None, description="why the worker last failed to start")
    gl_limits: WorkerGL | None = Field(None, description="its GL's limits, once it is ready")


class Ready(BaseModel):
    ready: bool
    draining: bool
    workers: list[Worker]
    gl_limits: GLLimits | None = Field(None, description="what a submitted scene must fit")


class TexcoordsLayer(BaseModel):
    index: int
    effect: str
    components: list[str]
    coords: list[Any] = Field(description="per frame: one row of components per vertex")
    valid: list[Any] = Field(description="per frame: one bool per vertex")


class Texcoords(BaseModel):
    """texcoords.json (DESIGN §4): the positions the coordinates align to, the frame times,
    and each layer's coordinates and valid mask."""

    positions: list[list[float]]
    times: list[float]
    layers: list[TexcoordsLayer]


class SweepValue(BaseModel):
    pointer: str
    value: Any


class SweepCell(BaseModel):
    index: int = Field(ge=0)
    values: list[SweepValue]
    label: str = Field(description="the cell's values, as the contact sheet labels it")
    job: Job | None = Field(None, description="null once the job has expired or been deleted")


class SweepLinks(BaseModel):
    self_: str = Field(alias="self")
    sheet: str | None = Field(None, description="the contact sheet, once every cell succeeded")

    model_config = ConfigDict(populate_by_name=True)


class Sweep(BaseModel):
    """A sweep (DESIGN §16): one job per combination of the varied values."""

    id: str = Field(pattern=r"^[A-Za-z0-9_-]{1,64}$")
    status: Literal["queued", "running", "succeeded", "failed", "expired"] = Field(
        description="succeeded: every cell did; failed: every cell is done and one did not;"
        " expired: a cell's job is gone; running: a cell is running; else queued"
    )
    created_at: str
    columns: int = Field(ge=1, description="cells per row of the sheet: the last pointer's values")
    cells: list[SweepCell]
    links: SweepLinks
