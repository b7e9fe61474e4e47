"""How a delivery is signed: Standard Webhooks 1.0, by the ``standardwebhooks`` package."""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable
from typing import Any

from standardwebhooks.webhooks import Webhook as Signer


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


def live(row: dict[str, Any], now: float) -> list[tuple[str, float | None]]:
    """The secrets that sign now, newest first."""
    return [(s, exp) for s, exp in row["secrets"] if exp is None or exp > now]
