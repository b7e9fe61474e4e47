"""What both back-ends hold: the job row, a key, its events, a tenant's usage, the report of a
cache hit and the cursors of a page."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from schemas.jobs import JobStatus

ACTIVE = (JobStatus.queued.value, JobStatus.running.value)


def cached_report(source: dict[str, Any] | None, frames_total: int) -> dict[str, Any]:
    """The report of a job answered from an earlier job's files: that job's QA, accuracy and
    file digests, and no work done (DESIGN §11: ``frames_rendered = 0``)."""
    report = dict(source or {})
    report["timings_ms"] = {}
    report["work"] = {
        "frames_rendered": 0,
        "frames_reused": frames_total,
        "programs_compiled": 0,
        "program_cache_hits": 0,
    }
    return report


@dataclass(frozen=True)
class JobRow:
    id: str
    kind: str
    idem_key: str | None
    body_hash: str
    scene: str
    fault: str | None
    status: JobStatus
    attempts: int
    frames_done: int
    frames_total: int
    formats: list[str]
    texcoords: str
    created_at: float
    started_at: float | None
    finished_at: float | None
    worker: int | None
    cancel_requested: bool
    report: dict[str, Any] | None
    error: dict[str, Any] | None
    result_key: str = ""
    files: str = ""
    """The result directory's name: the job's own id, or a cache source's."""
    cached_from: str | None = None
    tenant: str = "local"
    labels: dict[str, str] = field(default_factory=dict)

    @property
    def digests(self) -> dict[str, str]:
        """The files its render wrote, each with its sha256: the manifest its attempt
        published (DESIGN §20), as its report records it; none yet."""
        return dict((self.report or {}).get("files") or {})

    @property
    def attempt(self) -> str:
        """The attempt whose prefix holds its files ("": a job from before attempts had
        prefixes, its files directly in its directory)."""
        return str((self.report or {}).get("attempt") or "")


@dataclass(frozen=True)
class KeyRow:
    """A key as stored: never its secret, only the secret's sha256."""

    id: str
    tenant: str
    scopes: tuple[str, ...]
    created_at: float
    expires_at: float | None
    revoked_at: float | None
    secret_sha256: str

    def live(self, now: float) -> bool:
        return self.revoked_at is None and (self.expires_at is None or now < self.expires_at)


QUOTA_COLUMNS = ("running_jobs", "queued_jobs", "work_pixels_24h", "stored_bytes")


JOB_CURSOR = r"^[0-9]{1,12}(\.[0-9]{1,20})?~[A-Za-z0-9_-]{1,64}$"
"""A position in a job list: the last job's creation time and id (``1797521116.03~Ab_c``).
Every string of this form is a position, so a cursor is never refused; a stale one just
starts after that point."""


AUDIT_CURSOR = r"^[0-9]{1,20}(-[0-9]{1,20})?$"
"""A position in the audit: the last record's sequence number (SQLite) or stream id (Redis)."""


def audit_position(cursor: str) -> tuple[int, int]:
    """An audit cursor as (number, sequence), each clamped to what a store can hold (a
    schema-valid cursor of 20 digits is past every record, never an error)."""
    head, _, tail = cursor.partition("-")
    return min(int(head), 2**62), min(int(tail or 0), 2**62)


def job_cursor(created_at: float, job_id: str) -> str:
    return f"{created_at!r}~{job_id}"


def job_page(rows: list[JobRow], limit: int) -> tuple[list[JobRow], str | None]:
    """A page of ``limit`` from ``limit + 1`` rows read, and the cursor after it (None: the
    last page)."""
    if len(rows) <= limit:
        return rows, None
    last = rows[limit - 1]
    return rows[:limit], job_cursor(last.created_at, last.id)


def parse_job_cursor(cursor: str) -> tuple[float, str]:
    at, job_id = cursor.split("~", 1)
    return float(at), job_id


@dataclass(frozen=True)
class TenantUsage:
    """What a tenant holds in the job store now: its active jobs and its results' bytes."""

    running: int
    queued: int
    result_bytes: int


@dataclass(frozen=True)
class Event:
    seq: int
    event: str
    data: dict[str, Any]


class IdempotencyConflictError(Exception):
    """The Idempotency-Key was used before with a different request body."""


class QueuedQuotaError(Exception):
    """``insert_job_within_quota``: the tenant already has ``queued`` queued jobs, its quota;
    nothing was written."""

    def __init__(self, queued: int) -> None:
        super().__init__(f"{queued} queued jobs")
        self.queued = queued


class WebhookCapError(Exception):
    """``put_webhook_within_cap``: the tenant already has ``have`` endpoints, its cap;
    nothing was written."""

    def __init__(self, have: int) -> None:
        super().__init__(f"{have} endpoints")
        self.have = have
