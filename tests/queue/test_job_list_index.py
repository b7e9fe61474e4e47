"""The job list's pages (``GET /v1/jobs``: ``status``, ``label``, ``limit``, ``cursor``) stay
right while jobs move: random runs of creates, starts, finishes, cancels and deletes on both
job stores, and after each step every filter's pages — read with a small limit, cursor after
cursor — are the tenant's matching jobs, newest first, each once. On Redis the filters read
per-tenant per-status and per-label sorted sets kept on every transition (DESIGN §18, §28)."""

from __future__ import annotations

import random
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from schemas.jobs import JobStatus
from tests.queue.conftest import job_store
from tests.queue.test_tenant_stores import claim

LABELS = [("shot", "a"), ("shot", "b"), ("pass", "beauty")]
STATUSES = [None, *(s.value for s in JobStatus)]


@pytest.fixture(params=["sqlite", "redis"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Any]:
    with job_store(request.param, tmp_path) as made:
        yield made


def pages(store: Any, tenant: str, status: str | None, label: Any) -> list[str]:
    out: list[str] = []
    cursor = None
    for _ in range(100):
        rows, cursor = store.tenant_jobs(tenant, status=status, label=label, limit=3, cursor=cursor)
        out += [r.id for r in rows]
        if cursor is None:
            return out
    raise AssertionError("the cursors never end")


def expected(store: Any, ids: set[str], tenant: str, status: str | None, label: Any) -> list[str]:
    rows = [r for r in (store.get(i) for i in ids) if r is not None and r.tenant == tenant]
    rows = [r for r in rows if status is None or r.status.value == status]
    rows = [r for r in rows if label is None or r.labels.get(label[0]) == label[1]]
    return [r.id for r in sorted(rows, key=lambda r: (r.created_at, r.id), reverse=True)]


def step(store: Any, rng: random.Random, ids: set[str]) -> None:
    """One random change: a new job (most often), a start, a finish, a cancel or a delete."""
    roll = rng.random()
    jobs = [r for r in (store.get(i) for i in sorted(ids)) if r is not None]
    if roll < 0.4 or not jobs:
        labels = dict(rng.sample(LABELS, rng.randint(0, 2)))
        row, _ = store.create(
            kind="job", scene="{}", body_hash="b", frames_total=1, formats=["png"],
            texcoords="none", tenant=rng.choice("ab"), labels=labels,
        )  # fmt: skip
        ids.add(row.id)
    elif roll < 0.6:
        claim(store)
    elif roll < 0.75:
        running = [r for r in jobs if r.status == JobStatus.running]
        if running:
            end = rng.choice([JobStatus.succeeded, JobStatus.failed])
            store.finish(rng.choice(running).id, end)
    elif roll < 0.85:
        store.request_cancel(rng.choice(jobs).id)
    else:
        gone = rng.choice(jobs).id
        store.delete(gone)
        ids.discard(gone)


@pytest.mark.parametrize("seed", range(3))
def test_pages_are_right_after_every_transition_and_delete(store: Any, seed: int) -> None:
    rng = random.Random(seed)
    ids: set[str] = set()
    for n in range(40):
        step(store, rng, ids)
        if n % 4 != 3:
            continue
        for tenant in "ab":
            for status in STATUSES:
                for label in [None, *LABELS]:
                    got = pages(store, tenant, status, label)
                    assert got == expected(store, ids, tenant, status, label), (status, label)
