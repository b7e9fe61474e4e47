"""A tenant's job by its id: the ownership check the routes share."""

from __future__ import annotations

from service.backend.rows import JobRow
from service.core.errors import ProblemError
from service.jobs.context import Services


def get(services: Services, tenant: str, job_id: str) -> JobRow:
    """The tenant's job, or a 404 problem — the same for another tenant's job as for none
    (DESIGN §18: existence is not visible across tenants)."""
    row = services.store.get(job_id)
    if row is None or row.tenant != tenant:
        raise ProblemError(404, f"no job {job_id}")
    return row
