"""Verifying a webhook delivery (Standard Webhooks 1.0, as the service signs them)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from standardwebhooks.webhooks import Webhook
from standardwebhooks.webhooks import WebhookVerificationError as _Invalid

from texgen_client.errors import WebhookVerificationError


def verify_webhook(
    body: bytes | str,
    headers: Mapping[str, str],
    secret: str | Sequence[str],
) -> dict[str, Any]:
    """The event (``{"type", "timestamp", "data"}``) of a delivery whose ``webhook-id``,
    ``webhook-timestamp`` and ``webhook-signature`` headers verify with ``secret`` (the
    endpoint's ``whsec_…``; or several — during a rotation the service signs with the old
    and the new secret, and either verifies). Pass the body exactly as received. Raises
    ``WebhookVerificationError`` for a changed byte, a wrong secret or a stale timestamp."""
    secrets = [secret] if isinstance(secret, str) else list(secret)
    lower = {k.lower(): v for k, v in headers.items()}
    for each in secrets:
        try:
            Webhook(each).verify(body, lower, json_parse=False)  # byte for byte
        except _Invalid:
            continue
        event = json.loads(body)
        if not isinstance(event, dict):
            raise WebhookVerificationError("the delivery's body is not an event object")
        return event
    raise WebhookVerificationError("no signature of this delivery verifies with the secret")
