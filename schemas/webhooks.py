"""API resources of webhooks (DESIGN §19): endpoints a tenant registers, and the deliveries
the service makes to them (Standard Webhooks 1.0).

The request bodies forbid unknown fields; the responses are what the service sends."""

from __future__ import annotations

from typing import Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, field_validator
from pydantic.config import JsonDict

EventType = Literal[
    "job.started",
    "job.progress",
    "job.succeeded",
    "job.failed",
    "job.cancelled",
    "sweep.completed",
]
EVENTS: tuple[EventType, ...] = get_args(EventType)
PING = "webhook.ping"
"""The event ``POST /v1/webhooks/{id}/ping`` sends (every endpoint takes it)."""

WEBHOOK_ID_PATTERN = r"^wh_[A-Za-z0-9_-]{16}$"
DELIVERY_ID_PATTERN = r"^msg_[A-Za-z0-9_-]{22}$"
SECRET_PATTERN = r"^whsec_[A-Za-z0-9+/]{43}=$"
URL_MAX = 2048
URL_REST = r"(?:[^\s/?#@\\]*@)?[^\s/?#@\\:][^\s/?#@\\]*(?:[/?#][^\s\\]*)?$"
"""After the scheme: a non-empty host (a user before it is the SSRF guard's to refuse, with
its reason), then a path; no space or backslash anywhere."""
URL_PATTERN = r"^[Hh][Tt][Tt][Pp][Ss]?://" + URL_REST
HTTPS_PATTERN = r"^[Hh][Tt][Tt][Pp][Ss]://" + URL_REST
"""The pattern the API document states when http is not allowed (``webhook_allow_http``)."""
URL_SCHEMA: JsonDict = {"format": "uri"}

DeliveryStatus = Literal["pending", "delivering", "delivered", "failed"]


def _events(value: list[EventType] | None) -> list[EventType] | None:
    if value is not None and len(set(value)) != len(value):
        raise ValueError("each event at most once")
    return value


class WebhookCreate(BaseModel):
    """``POST /v1/webhooks``: where to call, and for which events."""

    model_config = ConfigDict(extra="forbid", strict=True)

    url: str = Field(
        min_length=1,
        max_length=URL_MAX,
        pattern=URL_PATTERN,
        json_schema_extra=URL_SCHEMA,
        description="https://host[:port]/path; no user or password; the host must resolve to"
        " public addresses only (DESIGN §19)",
    )
    events: list[EventType] = Field(
        min_length=1, max_length=len(EVENTS), json_schema_extra={"uniqueItems": True}
    )
    description: str = Field("", max_length=256)

    _unique = field_validator("events")(_events)


class WebhookPatch(BaseModel):
    """``PATCH /v1/webhooks/{id}``: the fields to change; ``enabled: true`` turns an endpoint
    back on after a ``410`` (or ``false``) turned it off."""

    model_config = ConfigDict(extra="forbid", strict=True)

    url: str | None = Field(
        None, min_length=1, max_length=URL_MAX, pattern=URL_PATTERN, json_schema_extra=URL_SCHEMA
    )
    events: list[EventType] | None = Field(
        None, min_length=1, max_length=len(EVENTS), json_schema_extra={"uniqueItems": True}
    )
    description: str | None = Field(None, max_length=256)
    enabled: bool | None = None

    _unique = field_validator("events")(_events)


class WebhookLinks(BaseModel):
    model_config = ConfigDict(populate_by_name=True)

    self_: str = Field(alias="self")
    deliveries: str


class Webhook(BaseModel):
    """An endpoint as listed: never its secret."""

    id: str = Field(pattern=WEBHOOK_ID_PATTERN)
    url: str
    events: list[EventType]
    description: str
    enabled: bool
    disabled_reason: str | None = Field(
        None, description="why the service turned it off (the receiver answered 410)"
    )
    created_at: str
    secret_rotated_at: str | None = None
    links: WebhookLinks


class WebhookCreated(Webhook):
    """A new endpoint, or one whose secret was rotated: ``secret`` is in this answer only."""

    secret: str = Field(
        pattern=SECRET_PATTERN,
        description="whsec_ + base64 of 32 random bytes: verify deliveries with it",
    )


class WebhookList(BaseModel):
    items: list[Webhook]


class Delivery(BaseModel):
    """One event for one endpoint, and how its delivery went."""

    id: str = Field(pattern=DELIVERY_ID_PATTERN, description="the `webhook-id` header")
    webhook: str = Field(pattern=WEBHOOK_ID_PATTERN)
    type: str = Field(description="the event, e.g. job.succeeded")
    resource: str = Field(description="the job or sweep it is about")
    status: DeliveryStatus
    attempts: int = Field(ge=0)
    last_status_code: int | None = Field(None, description="the receiver's last answer")
    last_error: str | None = Field(None, description="why the last attempt failed")
    last_response: str | None = Field(None, description="its first 256 bytes")
    created_at: str
    next_attempt_at: str | None = None
    delivered_at: str | None = None


class DeliveryList(BaseModel):
    items: list[Delivery]
    next_cursor: str | None = None
