"""What both back-ends share: the job row, its events and the report of a cache hit, and the
two interfaces a back-end implements: the job store (state and events) and the job
queue (workers). The embedded back-end is SQLite + a local process pool (``store.JobStore``,
``pool.EmbeddedPool``); the distributed one is Redis + Celery (``redis_store.RedisJobStore``,
``celery_backend.CeleryQueue``). One conformance suite (tests/queue) runs against both."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from schemas.jobs import JobStatus, Worker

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


class Notifier(Protocol):
    def subscribe(self, job_id: str) -> Any: ...
    def unsubscribe(self, job_id: str, event: Any) -> None: ...
    async def wait(self, job_id: str, event: Any, timeout: float) -> None: ...


class Store(Protocol):
    notifier: Any

    def create(
        self,
        *,
        kind: str,
        scene: str,
        body_hash: str,
        frames_total: int,
        formats: list[str],
        texcoords: str,
        result_key: str = "",
        use_cache: bool = False,
        idem_key: str | None = None,
        fault: str | None = None,
        tenant: str = "local",
        labels: dict[str, str] | None = None,
    ) -> tuple[JobRow, bool]: ...
    def get(self, job_id: str) -> JobRow | None: ...
    def has_result(self, result_key: str) -> bool: ...
    def tenant_jobs(
        self,
        tenant: str,
        *,
        status: str | None,
        label: tuple[str, str] | None,
        limit: int,
        cursor: str | None,
    ) -> tuple[list[JobRow], str | None]: ...
    def tenant_usage(self, tenant: str) -> TenantUsage: ...
    def events_after(self, job_id: str, seq: int) -> list[Event]: ...
    def progress(self, job_id: str, done: int, total: int) -> None: ...
    def finish(
        self,
        job_id: str,
        status: JobStatus,
        *,
        report: dict[str, Any] | None = None,
        error: dict[str, Any] | None = None,
    ) -> bool: ...
    def requeue(self, job_id: str, reason: str, *, refund: bool = False) -> bool: ...
    def request_cancel(self, job_id: str) -> JobRow | None: ...
    def recover(self, max_attempts: int) -> list[str]: ...
    def counts(self) -> dict[str, int]: ...
    def queued(self) -> int: ...
    def expired(self, before: float) -> list[str]: ...
    def delete(self, job_id: str) -> str | None: ...
    def mean_run_s(self) -> float: ...
    def close(self) -> None: ...
    # tenants (DESIGN §18)
    def add_key(self, row: KeyRow) -> None: ...
    def get_key(self, key_id: str) -> KeyRow | None: ...
    def list_keys(self, tenant: str | None = None) -> list[KeyRow]: ...
    def revoke_key(self, key_id: str, at: float) -> KeyRow | None: ...
    def get_quota(self, tenant: str) -> dict[str, int | None]: ...
    def set_quota(self, tenant: str, limits: dict[str, int | None]) -> None: ...
    def audit(self, record: dict[str, Any]) -> None: ...
    def audit_page(
        self, tenant: str | None, limit: int, cursor: str | None
    ) -> tuple[list[dict[str, Any]], str | None]: ...
    def own_asset(self, tenant: str, asset: dict[str, Any], at: float) -> bool: ...
    def tenant_asset(self, tenant: str, asset_id: str) -> dict[str, Any] | None: ...
    def disown_asset(self, tenant: str, asset_id: str) -> int | None: ...
    def asset_bytes(self, tenant: str) -> int: ...
    def add_work(self, tenant: str, pixels: int, at: float) -> None: ...
    def work_since(self, tenant: str, since: float) -> list[tuple[float, int]]: ...
    # webhooks (DESIGN §19): endpoints and deliveries are dicts (service.webhooks)
    def put_webhook(self, row: dict[str, Any]) -> None: ...
    def get_webhook(self, tenant: str | None, webhook_id: str) -> dict[str, Any] | None: ...
    def update_webhook(
        self,
        tenant: str | None,
        webhook_id: str,
        change: Callable[[dict[str, Any]], dict[str, Any]],
    ) -> dict[str, Any] | None: ...
    def list_webhooks(self, tenant: str) -> list[dict[str, Any]]: ...
    def endpoints_of(self, tenant: str) -> list[dict[str, Any]]: ...
    def delete_webhook(self, tenant: str, webhook_id: str) -> bool: ...
    def add_deliveries(self, made: list[dict[str, Any]]) -> None: ...
    def claim_deliveries(
        self, now: float, lease_s: float, limit: int, token: str
    ) -> list[dict[str, Any]]: ...
    def settle_delivery(self, row: dict[str, Any], token: str) -> bool: ...
    def get_delivery(
        self, tenant: str, webhook_id: str, delivery_id: str
    ) -> dict[str, Any] | None: ...
    def deliveries_page(
        self, tenant: str, webhook_id: str, limit: int, cursor: str | None
    ) -> tuple[list[dict[str, Any]], str | None]: ...
    def retry_delivery(
        self, tenant: str, webhook_id: str, delivery_id: str, now: float
    ) -> dict[str, Any] | None: ...
    def drop_delivery(self, delivery_id: str) -> None: ...
    def pending_deliveries(self) -> int: ...
    def expire_deliveries(self, before: float) -> int: ...
    def open_sweep(self, sweep_id: str, tenant: str, at: float) -> None: ...
    def open_sweeps(self) -> list[tuple[str, str]]: ...
    def close_sweep(self, sweep_id: str, made: list[dict[str, Any]]) -> bool: ...


class JobQueue(Protocol):
    draining: bool

    def start(self) -> None: ...
    def drain(self) -> None: ...
    def enqueue(self, job_id: str) -> None: ...
    def cancel(self, job_id: str) -> None: ...
    def ready(self) -> bool: ...
    def workers(self) -> list[Worker]: ...
    def depth(self) -> int: ...


def retry_or_fail(
    store: Store,
    job_id: str,
    attempts: int,
    max_attempts: int,
    *,
    kind: str,
    reason: str,
    failed: str | None = None,
) -> bool:
    """The policy for an attempt that did not finish (its worker died, it ran over the time
    limit, the service stopped under it), the same on both back-ends: back to the queue with
    ``reason`` while attempts remain, else ``failed`` with ``kind`` and "``failed`` (default:
    ``reason``) on each of N attempts". True when the job failed."""
    if attempts < max_attempts:
        store.requeue(job_id, reason)
        return False
    message = f"{failed or reason} on each of {attempts} attempts"
    store.finish(job_id, JobStatus.failed, error={"kind": kind, "message": message})
    return True
