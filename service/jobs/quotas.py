"""Quotas per tenant (DESIGN §18): running jobs, queued jobs, work pixels per rolling 24 h
(§9's measure: frames × rendered pixels × supersample²) and stored bytes (results and
assets). Settings give the defaults (``TEXGEN_QUOTA_*``, unset: no limit); an admin's
override (``PUT /v1/tenants/{t}/quota``) replaces a default field by field.

The running-jobs quota is enforced where jobs start (the fair-share pick skips a tenant at
its limit, so its jobs wait in the queue); the others where work is asked for: a 429 problem
whose ``type`` ends in ``quota-exceeded``, naming the quota, with ``Retry-After`` where waiting
helps."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from typing import Any

from schemas import Scene
from schemas.tenants import QUOTAS, QuotaLimits, QuotaUsage
from service.backend.rows import TenantUsage
from service.core.errors import ProblemError
from service.files.space import full_message
from service.jobs.context import Services

QUOTA_EXCEEDED = "urn:texgen:problem:quota-exceeded"
INSUFFICIENT_STORAGE = "urn:texgen:problem:insufficient-storage"
DAY_S = 86400.0
FULL_RETRY_S = 10


@contextmanager
def admitting(store: Any) -> Iterator[None]:
    """Where a quota's check and the write it allows must be one step (DESIGN §28: 50
    concurrent submits against ``queued_jobs = 5`` accept exactly 5): the embedded store's
    ``exclusive`` — one SQLite write transaction (``BEGIN IMMEDIATE``) around both. A store
    without one checks inside its own atomic write (the Redis store's script)."""
    hold = getattr(store, "exclusive", None)
    with hold() if hold is not None else nullcontext():
        yield


def work_pixels(scene: Scene) -> int:
    """§9's measure of a job's work: frames × output pixels × supersample²."""
    ss = scene.knobs().supersample
    return len(scene.times()) * scene.output.width * scene.output.height * ss * ss


def limits_for(services: Services, tenant: str) -> QuotaLimits:
    """The tenant's override where it has one, else the setting ``quota_<name>``."""
    override = services.store.get_quota(tenant)
    return QuotaLimits(
        **{
            q: override[q] if override[q] is not None else getattr(services.settings, f"quota_{q}")
            for q in QUOTAS
        }
    )


def stored_bytes(services: Services, tenant: str, jobs: TenantUsage) -> int:
    """What the tenant stores: its jobs' results and its assets."""
    return jobs.result_bytes + services.store.asset_bytes(tenant)


def usage(services: Services, tenant: str, now: float | None = None) -> QuotaUsage:
    now = services.store.now() if now is None else now
    jobs = services.store.tenant_usage(tenant)
    work = sum(p for _, p in services.store.work_since(tenant, now - DAY_S))
    return QuotaUsage(
        running_jobs=jobs.running,
        queued_jobs=jobs.queued,
        work_pixels_24h=work,
        stored_bytes=stored_bytes(services, tenant, jobs),
    )


def exceeded(quota: str, detail: str, retry_after_s: float | None = None) -> ProblemError:
    headers = {"Retry-After": str(max(1, math.ceil(retry_after_s)))} if retry_after_s else {}
    return ProblemError(429, detail, type=QUOTA_EXCEEDED, quota=quota, headers=headers)


def check_space(services: Services) -> None:
    """507 with ``Retry-After`` while the disk the service writes to is under its floor
    (``disk_min_free_mb``, DESIGN §28): no new work until there is room; GET and DELETE (how
    a client frees space) go on."""
    where = None if services.room is None else services.room.short()
    if where is not None:
        raise ProblemError(
            507,
            full_message(where) + ": delete jobs or assets, or retry later",
            type=INSUFFICIENT_STORAGE,
            headers={"Retry-After": str(FULL_RETRY_S)},
        )


def queued_exceeded(services: Services, tenant: str, queued: int) -> ProblemError:
    """The answer when ``tenant`` has ``queued`` queued jobs, its quota."""
    wait = services.store.mean_run_s()
    return exceeded("queued_jobs", f"tenant {tenant} has {queued} queued jobs, its quota", wait)


def check_submit(services: Services, tenant: str, pixels: int) -> None:
    """Whether ``tenant`` may queue a job of ``pixels`` work now; else a 429 problem (507:
    the disk is full). (The queued-jobs quota is checked again where the job is written, in
    one transaction with the insert: ``Store.insert_job_within_quota``.)"""
    check_space(services)
    now = services.store.now()  # the work window's clock: the store's (DESIGN §28)
    cap = limits_for(services, tenant)
    jobs = services.store.tenant_usage(tenant)
    if cap.queued_jobs is not None and jobs.queued >= cap.queued_jobs:
        raise queued_exceeded(services, tenant, jobs.queued)
    if cap.stored_bytes is not None:
        stored = stored_bytes(services, tenant, jobs)
        if stored >= cap.stored_bytes:
            raise exceeded(
                "stored_bytes",
                f"tenant {tenant} stores {stored} bytes, its quota is {cap.stored_bytes}:"
                " delete jobs (DELETE /v1/jobs/{id}) or assets (DELETE /v1/assets/{id})",
            )
    if cap.work_pixels_24h is not None:
        _check_work(services, tenant, pixels, cap.work_pixels_24h, now)


def _check_work(services: Services, tenant: str, pixels: int, cap: int, now: float) -> None:
    window = services.store.work_since(tenant, now - DAY_S)
    used = sum(p for _, p in window)
    if used + pixels <= cap:
        return
    detail = (
        f"tenant {tenant} asked for {used} work pixels in the last 24 h; this job's {pixels}"
        f" would pass its quota of {cap}"
    )
    if pixels > cap:  # waiting cannot help
        raise exceeded("work_pixels_24h", detail + " on its own")
    # the oldest work rolls out of the window first: wait until enough of it has (the loop
    # always finds that point, the job alone being within the quota)
    left = used
    for at, p in window:
        left -= p
        if left + pixels <= cap:
            raise exceeded("work_pixels_24h", detail, at + DAY_S - now)


def check_upload(services: Services, tenant: str, size: int) -> None:
    check_space(services)
    cap = limits_for(services, tenant).stored_bytes
    if cap is None:
        return
    stored = stored_bytes(services, tenant, services.store.tenant_usage(tenant))
    if stored + size > cap:
        raise exceeded(
            "stored_bytes",
            f"tenant {tenant} stores {stored} bytes; {size} more would pass its quota of {cap}",
        )
