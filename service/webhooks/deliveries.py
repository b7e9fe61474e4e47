"""Webhook deliveries (DESIGN §19), the parts both back-ends share: the events a job's state
changes make, the deliveries they fan out to, their bodies, when one is retried, and a
delivery as the API shows it (endpoints: ``endpoints``; signatures: ``signing``).

A delivery is a plain dict, stored as it is by ``backend.embedded.webhooks`` (SQLite) and
``backend.distributed.webhooks`` (Redis); the sender (``sender``) delivers them."""

from __future__ import annotations

import json
import random
import secrets
from collections.abc import Iterable, Sequence
from typing import Any

from schemas.webhooks import PING, Delivery
from service.backend.rows import JobRow
from service.jobs.presenters import iso, to_job

BODY_MAX = 20_000
"""A delivery's body stays under this (the job's per-file links go first)."""
RESPONSE_READ = 4096
RESPONSE_KEPT = 256
PROGRESS_EVERY_S = 2.0
"""At most one ``job.progress`` per job this often."""

JOB_EVENTS = {  # the job store's events → the webhook events they make
    "running": "job.started",
    "progress": "job.progress",
    "succeeded": "job.succeeded",
    "failed": "job.failed",
    "cancelled": "job.cancelled",
}


def body(event: str, data: dict[str, Any], at: float) -> str:
    """``{"type", "timestamp", "data"}``, compact, under ``BODY_MAX``: the resource as its GET
    returns it, less its per-file links when they would not fit (``links.self`` has them),
    and only its id, status and link if even that is too big."""
    doc = {"type": event, "timestamp": iso(at), "data": data}
    text = json.dumps(doc, separators=(",", ":"))
    if len(text) >= BODY_MAX:
        links = data.get("links", {})
        for name in ("frames", "bakes", "animations"):
            if isinstance(links.get(name), list):
                links[name] = []
        for cell in data.get("cells", []):  # a sweep: each cell's job by its link alone
            if cell.get("job"):
                cell["job"] = {"id": cell["job"]["id"], "status": cell["job"]["status"]}
        text = json.dumps(doc, separators=(",", ":"))
    if len(text) >= BODY_MAX:  # still (a sweep of many long cells): its id, status and link
        least: dict[str, Any] = {k: data[k] for k in ("id", "status") if k in data}
        least["links"] = {"self": data.get("links", {}).get("self")}
        doc["data"] = least
        text = json.dumps(doc, separators=(",", ":"))
    return text


def job_data(row: JobRow) -> dict[str, Any]:
    return to_job(row).model_dump(mode="json", by_alias=True)


def job_event(event: str, progress_at: float | None, now: float) -> str | None:
    """The webhook event a job store event makes (None: none, or a progress event within
    ``PROGRESS_EVERY_S`` of the job's last one)."""
    kind = JOB_EVENTS.get(event)
    if kind == "job.progress" and progress_at is not None and now - progress_at < PROGRESS_EVERY_S:
        return None
    return kind


def fan_out(
    endpoints: Iterable[dict[str, Any]], event: str, resource: str, text: str, now: float
) -> list[dict[str, Any]]:
    """One pending delivery per enabled endpoint that takes ``event``, due now."""
    return [
        new_delivery(e, event, resource, text, now)
        for e in endpoints
        if e["enabled"] and (event == PING or event in e["events"])
    ]


def new_delivery(
    endpoint: dict[str, Any], event: str, resource: str, text: str, now: float
) -> dict[str, Any]:
    return {
        "id": "msg_" + secrets.token_urlsafe(16),
        "webhook": endpoint["id"],
        "tenant": endpoint["tenant"],
        "type": event,
        "resource": resource,
        "body": text,
        "status": "pending",
        "attempts": 0,
        "last_status_code": None,
        "last_error": None,
        "last_response": None,
        "created_at": now,
        "next_at": now,
        "delivered_at": None,
    }


def next_delay(
    attempts: int, delays: Sequence[float], rng: random.Random | None = None
) -> float | None:
    """Seconds until the next attempt after ``attempts`` failed ones (±20 % jitter), or None:
    the delays are used up and the delivery has failed."""
    if attempts > len(delays):
        return None
    return delays[attempts - 1] * (rng or random).uniform(0.8, 1.2)


def delivery(row: dict[str, Any]) -> Delivery:
    waiting = row["status"] in ("pending", "delivering")
    return Delivery(
        id=row["id"],
        webhook=row["webhook"],
        type=row["type"],
        resource=row["resource"],
        status=row["status"],
        attempts=row["attempts"],
        last_status_code=row["last_status_code"],
        last_error=row["last_error"],
        last_response=row["last_response"],
        created_at=iso(row["created_at"]) or "",
        next_attempt_at=iso(row["next_at"]) if waiting else None,
        delivered_at=iso(row["delivered_at"]),
    )
