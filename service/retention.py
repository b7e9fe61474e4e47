"""Retention: jobs finished longer ago than ``TEXGEN_RETENTION_S`` go, with the files no
remaining job shares, and so do the sweeps made before then. Above both ``jobs`` and
``sweeps`` (which builds on ``jobs``), so neither imports the other back."""

from __future__ import annotations

import logging
import time

from service import logs, sweeps
from service.backend import Store
from service.jobs import remove
from service.results import ResultStore

log = logging.getLogger("texgen.retention")


def expire(store: Store, results: ResultStore, retention_s: float) -> list[str]:
    """Delete what is past retention; returns the jobs' ids."""
    before = time.time() - retention_s
    gone = store.expired(before)
    for job_id in gone:
        remove(store, results, job_id)
        logs.log(log, logging.INFO, "job expired", job_id=job_id)
    for sweep_id in sweeps.expire(results, before):
        logs.log(log, logging.INFO, "sweep expired", sweep_id=sweep_id)
    return gone
