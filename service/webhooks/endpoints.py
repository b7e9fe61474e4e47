"""Webhook endpoints (DESIGN §19): their records and secrets, and the checks a change to one
passes (its URL may be called, it is the tenant's, it is enabled). An endpoint is a plain
dict, stored as it is by ``backend.embedded.webhooks`` and ``backend.distributed.webhooks``."""

from __future__ import annotations

import asyncio
import base64
import secrets
from typing import Any

from schemas.jobs import ProblemDetail
from schemas.webhooks import Webhook, WebhookCreate, WebhookLinks
from service.core import ssrf
from service.core.errors import ProblemError
from service.jobs.context import Services
from service.jobs.presenters import iso
from service.webhooks.sender import pin
from service.webhooks.signing import live

ROTATION_S = 24 * 3600.0
"""After a rotation the old secret signs too, for this long."""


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


RESOLVE_S = 5.0


MAX_ENDPOINTS = 32
"""A tenant's endpoints at most (each event fans out to every one)."""


async def check_url(services: Services, url: str, pointer: str = "/url") -> None:
    """422 naming ``pointer`` unless the SSRF guard lets a delivery call ``url`` now."""
    try:
        async with asyncio.timeout(RESOLVE_S):
            await pin(url, services.settings)
        return
    except ssrf.RefusedError as exc:
        why = str(exc)
    except TimeoutError:
        why = "its host did not resolve in time"
    raise ProblemError(
        422,
        "the webhook URL may not be called",
        errors=[ProblemDetail(pointer=pointer, message=why)],
    )


def no_webhook(webhook_id: str) -> ProblemError:
    """The answer for an unknown endpoint, and for another tenant's (DESIGN §18)."""
    return ProblemError(404, f"no webhook {webhook_id}")


def owned(services: Services, tenant: str, webhook_id: str) -> dict[str, Any]:
    row = services.store.get_webhook(tenant, webhook_id)
    if row is None:
        raise no_webhook(webhook_id)
    return row


def enabled(services: Services, tenant: str, webhook_id: str) -> dict[str, Any]:
    """The tenant's endpoint, or 404; 409 while it is disabled (nothing can be sent)."""
    row = owned(services, tenant, webhook_id)
    if not row["enabled"]:
        raise ProblemError(409, f"webhook {webhook_id} is disabled: PATCH enabled: true first")
    return row
