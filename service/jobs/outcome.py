"""What ends a job, the same on both back-ends: an attempt's outcome settled, a cancel, a
deletion with the files no other job shares."""

from __future__ import annotations

from typing import Any

from schemas.jobs import JobStatus
from service.backend.protocols import Store
from service.backend.rows import JobRow
from service.files.results import ResultStore
from service.jobs.context import Services


def remove(store: Store, results: ResultStore, job_id: str) -> None:
    """Delete a job; its files go too unless another job (a cache hit) shares them."""
    files = store.delete(job_id)
    if files is not None:
        results.remove(files)


def settle(
    store: Store,
    results: ResultStore,
    job_id: str,
    status: JobStatus,
    *,
    report: dict[str, Any] | None = None,
    error: dict[str, Any] | None = None,
) -> bool:
    """Record an attempt's outcome. A job deleted while it ran is gone: the files its
    attempt published are removed, so nothing is left that no job refers to."""
    if store.finish(job_id, status, report=report, error=error):
        return True
    if store.get(job_id) is None:
        results.remove(job_id)
    return False


def cancel(services: Services, row: JobRow) -> JobRow:
    """Cancel a queued job at once; ask a running one to stop before its next frame."""
    current = services.store.request_cancel(row.id) or row
    if current.status == JobStatus.running:
        services.pool.cancel(row.id)
    return current
