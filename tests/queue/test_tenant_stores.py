"""The tenants' records through each back-end's job store (DESIGN §18), one suite for SQLite
and Redis: keys, quota overrides, the audit's pages, asset ownership, the work window, the
job list's pages and filters, each tenant's usage, and the fair-share pick's order."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from schemas.jobs import JobStatus
from service.api.auth import new_key
from service.backend.embedded.store import JobStore
from tests.queue.conftest import job_store


@pytest.fixture(params=["sqlite", "redis"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Any]:
    with job_store(request.param, tmp_path) as made:
        yield made


def job(store: Any, tenant: str, **labels: str) -> Any:
    row, _ = store.create(
        kind="job", scene="{}", body_hash="b", frames_total=1, formats=["png"],
        texcoords="none", tenant=tenant, labels=labels,
    )  # fmt: skip
    return row


def claim(store: Any) -> str | None:
    """The job fair share starts next, claimed (as a worker of each back-end does)."""
    if isinstance(store, JobStore):
        row = store.claim_next(0)
        return row.id if row else None
    pick = store.next_fair()
    if pick is not None:
        assert store.claim(pick, "w", time.time() + 60, queued_only=True) is not None
    return pick  # type: ignore[no-any-return]


def test_keys(store: Any) -> None:
    row, key = new_key("t", ["jobs:read", "admin"], 1.0, now=1000.0)
    store.add_key(row)
    assert store.get_key(row.id) == row
    assert store.get_key("0" * 12) is None
    assert [k.id for k in store.list_keys("t")] == [row.id]
    assert store.list_keys("other") == []
    revoked = store.revoke_key(row.id, 2000.0)
    assert revoked.revoked_at == 2000.0 and not revoked.live(1500.0)
    assert store.revoke_key(row.id, 3000.0).revoked_at == 2000.0  # the first revocation
    assert store.revoke_key("0" * 12, 1.0) is None
    assert row.live(1000.0 + 86399) and not row.live(1000.0 + 86400)  # expiry
    assert key.split("_", 2)[2] not in repr(store.get_key(row.id))


def test_quotas_audit_assets_work(store: Any) -> None:
    assert store.get_quota("t") == dict.fromkeys(
        ("running_jobs", "queued_jobs", "work_pixels_24h", "stored_bytes")
    )
    store.set_quota("t", {"queued_jobs": 3, "stored_bytes": 0})
    assert store.get_quota("t")["queued_jobs"] == 3 and store.get_quota("t")["stored_bytes"] == 0
    assert store.get_quota("u")["queued_jobs"] is None
    for k in range(5):
        tenant = "t" if k != 2 else "u"
        store.audit({"time": float(k), "tenant": tenant, "key_id": None, "action": f"a{k}",
                     "resource": "/r", "status": 200, "request_id": None})  # fmt: skip
    page, cursor = store.audit_page("t", 2, None)
    assert [r["action"] for r in page] == ["a4", "a3"] and cursor is not None
    page, cursor = store.audit_page("t", 2, cursor)
    assert [r["action"] for r in page] == ["a1", "a0"] and cursor is None
    everyone, _ = store.audit_page(None, 10, None)
    assert [r["action"] for r in everyone] == ["a4", "a3", "a2", "a1", "a0"]
    # every schema-valid cursor is a position: past every record, or before the first
    huge = "9" * 20 + "-" + "9" * 20
    assert [r["action"] for r in store.audit_page(None, 10, huge)[0]] == [
        r["action"] for r in everyone]  # fmt: skip
    assert store.audit_page(None, 10, "0-0") == ([], None)
    assert store.audit_page("t", 10, "9" * 20)[0][0]["action"] == "a4"
    mesh = {"id": "x" * 64, "size": 10, "media_type": "model/obj", "format": "obj"}
    other = {**mesh, "media_type": "application/octet-stream", "format": None}
    assert store.own_asset("t", mesh, 1.0) is True
    assert store.own_asset("t", other, 2.0) is False  # once per tenant: the first stays
    assert store.own_asset("u", other, 2.0) is True
    assert store.tenant_asset("t", "x" * 64) == mesh
    assert store.tenant_asset("u", "x" * 64) == other  # each tenant's own description
    assert store.tenant_asset("v", "x" * 64) is None
    assert store.asset_bytes("t") == 10 and store.asset_bytes("v") == 0
    assert store.disown_asset("v", "x" * 64) is None
    assert store.disown_asset("t", "x" * 64) == 1  # u still has the bytes
    assert store.disown_asset("u", "x" * 64) == 0
    assert store.asset_bytes("t") == 0 and store.tenant_asset("u", "x" * 64) is None
    now = time.time()
    store.add_work("t", 100, now - 90000)  # older than a day
    store.add_work("t", 7, now - 10)
    store.add_work("t", 5, now)
    assert [p for _, p in store.work_since("t", now - 86400)] == [7, 5]
    assert store.work_since("u", 0) == []


def test_job_list_and_usage(store: Any) -> None:
    made = [job(store, "t", shot=str(k % 2)) for k in range(5)]
    job(store, "u")
    ids = [r.id for r in made][::-1]  # newest first
    seen, cursor = [], None
    while True:
        rows, cursor = store.tenant_jobs("t", status=None, label=None, limit=2, cursor=cursor)
        seen += [r.id for r in rows]
        if cursor is None:
            break
    assert seen == ids
    rows, _ = store.tenant_jobs("t", status=None, label=("shot", "1"), limit=10, cursor=None)
    assert [r.id for r in rows] == [made[3].id, made[1].id]
    assert all(r.labels["shot"] == "1" and r.tenant == "t" for r in rows)
    usage = store.tenant_usage("t")
    assert (usage.running, usage.queued, usage.result_bytes) == (0, 5, 0)
    first = claim(store)
    assert first == made[0].id
    store.finish(first, JobStatus.succeeded, report={"bytes": 99})
    usage = store.tenant_usage("t")
    assert (usage.running, usage.queued, usage.result_bytes) == (0, 4, 99)
    rows, _ = store.tenant_jobs("t", status="succeeded", label=None, limit=10, cursor=None)
    assert [r.id for r in rows] == [first]
    store.delete(first)
    assert store.tenant_usage("t").result_bytes == 0


def test_fair_share_order(store: Any) -> None:
    """Fewest running first; ties: the tenant whose last job started longest ago (never:
    first); then the oldest queued job. A tenant at its running quota is skipped."""
    a = [job(store, "a") for _ in range(4)]
    b = [job(store, "b") for _ in range(2)]
    c = job(store, "c")
    order = [claim(store) for _ in range(7)]
    # a0 (nobody runs: the oldest); b and c run none: b (older head), then c; a, b and c
    # run one each: a's last start is the oldest -> a1; b runs 1, a 2 -> b1; then a is left
    assert order == [a[0].id, b[0].id, c.id, a[1].id, b[1].id, a[2].id, a[3].id]
    assert claim(store) is None
    store.set_quota("d", {"running_jobs": 1})
    d = [job(store, "d") for _ in range(2)]
    assert claim(store) == d[0].id
    assert claim(store) is None  # d's second job waits for its first
    e = [job(store, "e") for _ in range(2)]  # the service's default: 1 running job at most
    assert default_cap(store, 1) == e[0].id
    assert default_cap(store, 1) is None
    assert default_cap(store, None) == e[1].id  # no default: no limit


def default_cap(store: Any, cap: int | None) -> str | None:
    """A claim under the service's default running-jobs quota ``cap``."""
    if isinstance(store, JobStore):
        row = store.claim_next(0, cap)
        return row.id if row else None
    store.publish_defaults(cap)
    return claim(store)
