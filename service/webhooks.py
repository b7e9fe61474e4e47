"""Webhooks (DESIGN §19), the parts both back-ends share: endpoint records and their secrets,
the events a job's state changes make, the deliveries they fan out to, how a delivery is
signed (Standard Webhooks 1.0, by the ``standardwebhooks`` package) and when it is retried.

An endpoint and a delivery are plain dicts, stored as they are by ``webhook_sql`` (SQLite)
and ``webhook_redis`` (Redis); the sender (``webhook_sender``) delivers them."""

from __future__ import annotations

import base64
import datetime as dt
import json
import random
import secrets
from collections.abc import Iterable, Sequence
from typing import Any

from standardwebhooks.webhooks import Webhook as Signer

from schemas.webhooks import PING, Delivery, Webhook, WebhookCreate, WebhookLinks
from service.backend import JobRow
from service.resources import iso, to_job

ROTATION_S = 24 * 3600.0
"""After a rotation the old secret signs too, for this long."""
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


def webhook_path(webhook_id: str) -> str:
    return f"/v1/webhooks/{webhook_id}"


def new_secret() -> str:
    return "whsec_" + base64.b64encode(secrets.token_bytes(32)).decode()


def new_endpoint(tenant: str, body: WebhookCreate, now: float) -> tuple[dict[str, Any], str]:
    """The record of a new endpoint, and its secret (the answer shows it this once)."""
    secret = new_secret()
    row = {
        "id": "wh_" + secrets.token_urlsafe(12),
        "tenant": tenant,
        "url": body.url,
        "events": list(body.events),
        "description": body.description,
        "enabled": True,
        "disabled_reason": None,
        "created_at": now,
        "rotated_at": None,
        "secrets": [[secret, None]],
    }
    return row, secret


def rotated(row: dict[str, Any], now: float, secret: str) -> dict[str, Any]:
    """The endpoint signing with ``secret`` (``new_secret()``); the secrets it had sign for
    ``ROTATION_S`` more."""
    until = now + ROTATION_S
    old = [[s, min(exp, until) if exp else until] for s, exp in live(row, now)]
    return {**row, "secrets": [[secret, None], *old], "rotated_at": now}


def live(row: dict[str, Any], now: float) -> list[tuple[str, float | None]]:
    """The secrets that sign now, newest first."""
    return [(s, exp) for s, exp in row["secrets"] if exp is None or exp > now]


def signature(secrets_: Iterable[str], msg_id: str, timestamp: int, body: bytes) -> str:
    """``webhook-signature``: ``v1,<base64 HMAC-SHA256>`` per live secret, space-separated."""
    at = dt.datetime.fromtimestamp(timestamp, dt.UTC)
    return " ".join(Signer(s).sign(msg_id, at, body) for s in secrets_)


def headers(row: dict[str, Any], delivery: dict[str, Any], timestamp: int) -> dict[str, str]:
    """The headers of one attempt (``webhook-timestamp`` is the attempt's)."""
    body = delivery["body"].encode()
    return {
        "content-type": "application/json",
        "user-agent": "Texgen-Webhooks/1",
        "webhook-id": delivery["id"],
        "webhook-timestamp": str(timestamp),
        "webhook-signature": signature(
            (s for s, _ in live(row, timestamp)), delivery["id"], timestamp, body
        ),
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


def endpoint(row: dict[str, Any]) -> Webhook:
    base = webhook_path(row["id"])
    return Webhook(
        id=row["id"],
        url=row["url"],
        events=row["events"],
        description=row["description"],
        enabled=row["enabled"],
        disabled_reason=row["disabled_reason"],
        created_at=iso(row["created_at"]) or "",
        secret_rotated_at=iso(row["rotated_at"]),
        links=WebhookLinks(self_=base, deliveries=f"{base}/deliveries"),
    )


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
