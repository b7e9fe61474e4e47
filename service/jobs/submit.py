"""Submitting a job, written once for both back-ends (DESIGN §11): a validated scene stored
as canonical JSON, its result key looked up (a cache hit), its quotas and the queue's room
checked, then queued (what ends a job: ``outcome``; ``retention`` expires old ones)."""

from __future__ import annotations

import hashlib
import logging
import math
from functools import cache
from importlib import metadata
from typing import Any

from schemas import Scene, canonical
from schemas.jobs import JobStatus
from schemas.scene import render_canonical
from service.backend.rows import IdempotencyConflictError, JobRow, QueuedQuotaError
from service.core.errors import ProblemError
from service.jobs import quotas
from service.jobs.context import Services

log = logging.getLogger("texgen.jobs")


@cache
def texgen_version() -> str:
    """The installed package's version, read once (it is part of every result key)."""
    try:
        return metadata.version("texgen")
    except metadata.PackageNotFoundError:  # a source tree that is not installed
        return "0+unknown"


def result_key(scene_json: str, png_compression: int, tenant: str) -> str:
    """sha256 of what decides a result's bytes — the canonical scene (without its labels),
    Texgen's version and the PNG settings (DESIGN §11) — and of whose it is: a cache hit is
    always the tenant's own (§18)."""
    head = f"texgen {texgen_version()}\npng_compression {png_compression}\ntenant {tenant}\n"
    return hashlib.sha256((head + scene_json).encode()).hexdigest()


def retry_after(services: Services) -> str:
    """Seconds until the queue has room, estimated from its depth and the mean run time."""
    queued = services.store.queued()
    per_job = services.store.mean_run_s()
    return str(max(1, math.ceil(queued * per_job / services.settings.workers)))


def _known_fault(fault: str | None) -> bool:
    from testing.faults import FAULTS  # only with TEXGEN_FAULT_INJECTION on

    return fault in FAULTS


def _fields(
    services: Services,
    tenant: str,
    scene: Scene,
    *,
    kind: str,
    idem_key: str | None,
    fault: str | None,
) -> dict[str, Any]:
    """The job store's fields of a new job of ``tenant``'s for ``scene``."""
    text = canonical(scene)
    return {
        "kind": kind,
        "scene": text,
        "body_hash": hashlib.sha256(text.encode()).hexdigest(),
        "result_key": result_key(
            render_canonical(scene), services.settings.png_compression, tenant
        ),
        "frames_total": len(scene.times()),
        "formats": list(scene.output.formats),
        "texcoords": scene.output.texcoords,
        "idem_key": None if idem_key is None else f"{tenant}:{idem_key}",
        "fault": fault,
        "tenant": tenant,
        "labels": dict(scene.labels),
    }


def _over_quota(
    services: Services, tenant: str, pixels: int, *, cache_key: str | None
) -> ProblemError | None:
    """Raise the quota ``tenant`` is over, unless a cache hit (of ``cache_key``, when the job
    may be one) answers the job: then return it (None: within every quota)."""
    try:
        quotas.check_submit(services, tenant, pixels)
    except ProblemError as exc:
        # over a quota, only a cache hit goes on (it takes no work and no queue room): no
        # job is made that a worker could claim before it is refused
        if cache_key is None or not services.store.has_result(cache_key):
            raise
        return exc  # ... unless its source went in between: then refused after create
    return None


def submit(
    services: Services,
    tenant: str,
    scene: Scene,
    *,
    kind: str = "job",
    use_cache: bool = True,
    idem_key: str | None = None,
    fault: str | None = None,
) -> tuple[JobRow, bool]:
    """Store a validated scene as ``tenant``'s job: answered from an identical succeeded job
    of the tenant's when there is one (and ``use_cache``), else queued; 429 when the queue is
    full or a quota is, 503 while draining. Returns the job and whether it is new (False: an
    ``idem_key`` replay; idempotency keys are the tenant's own too)."""
    if services.closing or services.pool.draining:
        raise ProblemError(503, "the service is shutting down", headers={"Retry-After": "5"})
    fault = fault if services.settings.fault_injection and _known_fault(fault) else None
    use_cache = use_cache and services.settings.result_cache and fault is None
    fields = _fields(services, tenant, scene, kind=kind, idem_key=idem_key, fault=fault)
    key = fields["result_key"]
    # a cache hit with expect is queued, its comparison run on a worker (DESIGN §25)
    source = services.store.cache_source(key) if use_cache and scene.expect else None
    use_cache = use_cache and scene.expect is None
    pixels = 0 if source is not None else quotas.work_pixels(scene)
    cached_from = None if source is None else source.id
    with quotas.admitting(services.store):  # the checks and the insert: one step
        row, created = _admit(
            services, tenant, pixels, fields, use_cache=use_cache, cached_from=cached_from
        )
    if created and row.status != JobStatus.succeeded:
        services.pool.enqueue(row.id)
    elif created:
        services.metrics.cache_hits.inc()
    return row, created


def _admit(
    services: Services,
    tenant: str,
    pixels: int,
    fields: dict[str, Any],
    *,
    use_cache: bool,
    cached_from: str | None,
) -> tuple[JobRow, bool]:
    """The job made when ``tenant`` is within its quotas and the queue has room (or a cache
    hit answers it); else the 429 it is over."""
    key = fields["result_key"]
    quota = _over_quota(services, tenant, pixels, cache_key=key if use_cache else None)
    full = services.store.queued() >= services.settings.queue_capacity
    max_queued = quotas.limits_for(services, tenant).queued_jobs
    try:
        row, created = services.store.insert_job_within_quota(
            max_queued, use_cache=use_cache, cached_from=cached_from, **fields
        )
    except IdempotencyConflictError:
        raise ProblemError(
            422, "this Idempotency-Key was used with a different scene", errors=[]
        ) from None
    except QueuedQuotaError as exc:  # a concurrent submit took the last room
        raise quotas.queued_exceeded(services, tenant, exc.queued) from None
    if not created or row.status == JobStatus.succeeded:
        return row, created
    if quota is not None:
        services.store.delete(row.id)
        raise quota
    if full:  # a cache hit needs no queue room; a new render does
        services.store.delete(row.id)
        raise ProblemError(
            429,
            f"the queue holds {services.settings.queue_capacity} jobs, its capacity",
            headers={"Retry-After": retry_after(services)},
        )
    services.store.add_work(tenant, pixels, services.store.now())
    return row, created
