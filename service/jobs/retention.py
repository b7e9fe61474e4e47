"""Retention: jobs finished longer ago than ``TEXGEN_RETENTION_S`` go, with the files no
remaining job shares, and so do the sweeps made before then. Above both ``jobs`` and
``sweeps`` (which builds on ``jobs``), so neither imports the other back."""

from __future__ import annotations

import logging

from service.backend.protocols import Store
from service.core import logs
from service.files.results import ResultStore
from service.jobs import sweeps
from service.jobs.outcome import remove

log = logging.getLogger("texgen.retention")


def expire(
    store: Store, results: ResultStore, retention_s: float, stale_s: float | None = None
) -> list[str]:
    """Delete what is past retention, and (with ``stale_s``) the attempts that died before
    publishing, older than that (DESIGN §20); returns the jobs' ids."""
    before = store.now() - retention_s  # the store's clock, as its finished_at
    gone = store.expired(before)
    for job_id in gone:
        remove(store, results, job_id)
        logs.log(log, logging.INFO, "job expired", job_id=job_id)
    for sweep_id in sweeps.expire(results, before):
        logs.log(log, logging.INFO, "sweep expired", sweep_id=sweep_id)
    if n := store.expire_deliveries(before):
        logs.log(log, logging.INFO, "webhook deliveries expired", deliveries=n)
    if stale_s is not None:
        for prefix in results.clean(stale_s):
            logs.log(log, logging.INFO, "dead attempt removed", prefix=prefix)
    return gone
