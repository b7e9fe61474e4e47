"""Webhook endpoints and deliveries through each back-end's job store (DESIGN §19), one suite
for SQLite and Redis: a job's state change fans out to its tenant's subscribed endpoints in
the same write, progress at most every 2 s, claims are leases (one holder; a lapsed one is
taken over and the old holder's late outcome is refused), the log's pages, a retry, a
sweep closed once, deletion and retention."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from schemas.jobs import JobStatus
from schemas.webhooks import WebhookCreate
from service.webhooks import deliveries, endpoints
from tests.queue.conftest import job_store
from tests.queue.test_tenant_stores import claim, job


@pytest.fixture(params=["sqlite", "redis"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Any]:
    with job_store(request.param, tmp_path) as made:
        yield made


def endpoint(store: Any, tenant: str, *events: str) -> dict[str, Any]:
    body = WebhookCreate(url="https://h.example.com/x", events=list(events))  # type: ignore[arg-type]
    row, _ = endpoints.new_endpoint(tenant, body, time.time())
    store.put_webhook(row)
    return row


def logged(store: Any, row: dict[str, Any]) -> list[dict[str, Any]]:
    items, _ = store.deliveries_page(row["tenant"], row["id"], 100, None)
    return items  # type: ignore[no-any-return]


def test_state_changes_fan_out_to_subscribed_endpoints(store: Any) -> None:
    done = endpoint(store, "a", "job.succeeded", "job.failed")
    every = endpoint(store, "a", "job.started", "job.progress", "job.succeeded")
    theirs = endpoint(store, "b", "job.succeeded")
    off = endpoint(store, "a", "job.succeeded")
    store.put_webhook({**off, "enabled": False})
    j = job(store, "a")
    assert logged(store, every) == []  # queued: no event
    assert claim(store) == j.id
    store.progress(j.id, 1, 3)
    store.progress(j.id, 2, 3)  # within 2 s of the last: none
    assert store.finish(j.id, JobStatus.succeeded, report={"bytes": 1})
    assert [d["type"] for d in logged(store, every)] == [
        "job.succeeded", "job.progress", "job.started"]  # fmt: skip
    assert [d["type"] for d in logged(store, done)] == ["job.succeeded"]
    assert logged(store, theirs) == [] and logged(store, off) == []
    body = json.loads(logged(store, done)[0]["body"])
    assert body["type"] == "job.succeeded" and body["data"]["id"] == j.id
    assert body["data"]["status"] == "succeeded" and body["data"]["links"]["self"] == (
        f"/v1/jobs/{j.id}"
    )
    started = json.loads(logged(store, every)[-1]["body"])
    assert started["data"]["status"] == "running"  # the job as it was at that change
    assert store.pending_deliveries() == 4
    # a cancelled queued job, and a cache hit, make their events too
    c = job(store, "a")
    store.request_cancel(c.id)
    assert [d["type"] for d in logged(store, done)] == ["job.succeeded"]  # not subscribed
    cancel = endpoint(store, "a", "job.cancelled")
    store.request_cancel(job(store, "a").id)
    assert [d["type"] for d in logged(store, cancel)] == ["job.cancelled"]


def test_a_claim_is_a_lease(store: Any) -> None:
    row = endpoint(store, "a", "job.succeeded")
    now = time.time()
    made = [
        deliveries.new_delivery(row, "webhook.ping", "/x", "{}", now + k / 1e3) for k in range(3)
    ]
    store.add_deliveries(made)
    first = store.claim_deliveries(now + 1, 30.0, 2, "one")
    assert [d["id"] for d in first] == [made[0]["id"], made[1]["id"]]  # oldest due first
    second = store.claim_deliveries(now + 1, 30.0, 10, "two")
    assert [d["id"] for d in second] == [made[2]["id"]]  # not the leased ones
    assert store.claim_deliveries(now + 1, 30.0, 10, "three") == []
    # the first holder settles one; the other's lease lapses and is taken over
    ok = {**first[0], "status": "delivered", "attempts": 1, "next_at": None,
          "delivered_at": now + 1, "last_status_code": 204}  # fmt: skip
    assert store.settle_delivery(ok, "one")
    assert not store.settle_delivery(ok, "one")  # once
    taken = store.claim_deliveries(now + 40, 30.0, 10, "four")
    assert {d["id"] for d in taken} == {made[1]["id"], made[2]["id"]}
    late = {**first[1], "status": "failed", "attempts": 1, "next_at": None}
    assert not store.settle_delivery(late, "one")  # its lease went to "four"
    retry = {**taken[0], "status": "pending", "attempts": 1, "next_at": now + 100.0,
             "last_error": "the receiver answered 500"}  # fmt: skip
    assert store.settle_delivery(retry, "four")
    assert store.settle_delivery({**taken[1], "status": "delivered", "next_at": None}, "four")
    assert store.claim_deliveries(now + 99, 30.0, 10, "five") == []  # not due yet
    assert [d["id"] for d in store.claim_deliveries(now + 101, 30.0, 10, "five")] == [
        taken[0]["id"]]  # fmt: skip
    got = store.get_delivery("a", row["id"], made[0]["id"])
    assert got["status"] == "delivered" and got["last_status_code"] == 204
    assert store.get_delivery("b", row["id"], made[0]["id"]) is None  # another tenant's
    assert store.get_delivery("a", "wh_" + "x" * 16, made[0]["id"]) is None


def test_log_pages_retry_delete_and_retention(store: Any) -> None:
    row = endpoint(store, "a", "job.succeeded")
    now = time.time()
    made = [deliveries.new_delivery(row, "webhook.ping", "/x", "{}", now + k) for k in range(5)]
    store.add_deliveries(made)
    seen, cursor = [], None
    while True:
        items, cursor = store.deliveries_page("a", row["id"], 2, cursor)
        seen += [d["id"] for d in items]
        if cursor is None:
            break
    assert seen == [d["id"] for d in reversed(made)]  # newest first, each once
    assert store.deliveries_page("b", row["id"], 10, None) == ([], None)
    claimed = store.claim_deliveries(now + 10, 30.0, 1, "t")
    failed = {**claimed[0], "status": "failed", "attempts": 8, "next_at": None}
    assert store.settle_delivery(failed, "t")
    again = store.retry_delivery("a", row["id"], failed["id"], now - 1)  # due before the rest
    assert again["status"] == "pending" and again["attempts"] == 8
    assert store.retry_delivery("b", row["id"], failed["id"], now) is None
    assert [d["id"] for d in store.claim_deliveries(now + 20, 30.0, 1, "u")] == [failed["id"]]
    assert store.retry_delivery("a", row["id"], failed["id"], now)["status"] == "delivering"
    # retention forgets finished deliveries only
    for d in store.claim_deliveries(now + 30, 30.0, 10, "v"):
        store.settle_delivery({**d, "status": "delivered", "next_at": None}, "v")
    assert store.expire_deliveries(now + 2.5) == 2  # the first three, less the one in flight
    assert len(logged(store, row)) == 3
    assert not store.delete_webhook("b", row["id"])
    assert store.delete_webhook("a", row["id"])
    assert store.get_webhook("a", row["id"]) is None and logged(store, row) == []
    assert store.pending_deliveries() == 0


def test_a_sweep_closes_once(store: Any) -> None:
    row = endpoint(store, "a", "sweep.completed")
    store.open_sweep("s1", "a", 1.0)
    store.open_sweep("s2", "a", 2.0)
    store.open_sweep("s1", "a", 3.0)  # again: no second entry
    assert store.open_sweeps() == [("s1", "a"), ("s2", "a")]
    made = deliveries.fan_out([row], "sweep.completed", "/v1/sweeps/s1", "{}", time.time())
    assert store.close_sweep("s1", made)
    assert not store.close_sweep("s1", made)  # the second sender writes nothing
    assert [d["id"] for d in logged(store, row)] == [made[0]["id"]]
    assert store.open_sweeps() == [("s2", "a")]
    assert store.get_webhook(None, row["id"])["id"] == row["id"]
    assert store.get_webhook("b", row["id"]) is None
    assert [w["id"] for w in store.list_webhooks("a")] == [row["id"]]


def test_updates_are_one_write_and_orphans_go(store: Any) -> None:
    row = endpoint(store, "a", "job.succeeded")
    assert store.update_webhook("b", row["id"], lambda r: {**r, "url": "x"}) is None
    off = store.update_webhook("a", row["id"], lambda r: {**r, "enabled": False})
    assert off["enabled"] is False and store.get_webhook("a", row["id"])["enabled"] is False
    assert store.endpoints_of("a") == []  # a disabled endpoint takes no events
    gone = "wh_" + "0" * 16
    assert store.update_webhook(None, gone, lambda r: r) is None
    assert store.get_webhook(None, gone) is None  # an update never makes one
    d = deliveries.new_delivery(row, "webhook.ping", "/x", "{}", time.time())
    store.add_deliveries([d])
    assert store.pending_deliveries() == 1
    store.drop_delivery(d["id"])
    assert logged(store, row) == [] and store.pending_deliveries() == 0
