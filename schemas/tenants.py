"""API resources of tenants (DESIGN §18): keys, quotas, the audit log, the job list.

The request bodies forbid unknown fields; the responses are what the service sends."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field
from pydantic_core import PydanticCustomError

from schemas.jobs import Job

Scope = Literal["jobs:read", "jobs:write", "assets:write", "webhooks", "admin"]
SCOPES: tuple[Scope, ...] = ("jobs:read", "jobs:write", "assets:write", "webhooks", "admin")
TENANT_PATTERN = r"^[a-z0-9][a-z0-9_-]{0,63}$"
TenantName = Annotated[
    str,
    Field(
        pattern=TENANT_PATTERN,
        description="a tenant: lower-case letters, digits, '-' and '_', at most 64",
    ),
]
KEY_ID_PATTERN = r"^[0-9a-f]{12}$"


class KeyCreate(BaseModel):
    """``POST /v1/keys``: a key for a tenant, with its scopes."""

    model_config = ConfigDict(extra="forbid", strict=True)

    tenant: TenantName
    scopes: list[Scope] = Field(min_length=1, max_length=len(SCOPES))
    expires_days: float | None = Field(
        None, gt=0, le=3650, description="the key stops working after this many days"
    )


class KeyInfo(BaseModel):
    """A key as listed: never its secret."""

    id: str = Field(pattern=KEY_ID_PATTERN)
    tenant: str
    scopes: list[Scope]
    created_at: str
    expires_at: str | None
    revoked_at: str | None


class KeyCreated(BaseModel):
    """A new key: ``key`` (``tg_<id>_<secret>``) is shown this once, stored only hashed."""

    id: str = Field(pattern=KEY_ID_PATTERN)
    key: str = Field(pattern=r"^tg_[0-9a-f]{12}_[A-Za-z0-9_-]{43,}$")
    tenant: str
    scopes: list[Scope]
    expires_at: str | None


class KeyList(BaseModel):
    items: list[KeyInfo]


def _whole(value: Any) -> Any:
    """A JSON Schema integer: an integer, or a number with no fraction (``3.0``); never a
    boolean or a string (pydantic's lax mode would take ``false`` for 0)."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise PydanticCustomError("int_type", "Input should be a valid integer")
    return value


Whole = BeforeValidator(_whole)

QuotaName = Literal["running_jobs", "queued_jobs", "work_pixels_24h", "stored_bytes"]
QUOTAS: tuple[QuotaName, ...] = ("running_jobs", "queued_jobs", "work_pixels_24h", "stored_bytes")


class QuotaLimits(BaseModel):
    """A tenant's limits; ``null``: the service's default (TEXGEN_QUOTA_*), which may be none."""

    model_config = ConfigDict(extra="forbid", strict=True)

    running_jobs: Annotated[int, Field(ge=0, le=1_000_000), Whole] | None = None
    queued_jobs: Annotated[int, Field(ge=0, le=1_000_000), Whole] | None = None
    work_pixels_24h: Annotated[int, Field(ge=0, le=10**18), Whole] | None = None
    stored_bytes: Annotated[int, Field(ge=0, le=10**18), Whole] | None = None


class QuotaUsage(BaseModel):
    running_jobs: int
    queued_jobs: int
    work_pixels_24h: int
    stored_bytes: int


class Quota(BaseModel):
    """``GET /v1/quota``: what the tenant may use (``null``: no limit) and what it uses."""

    tenant: str
    limits: QuotaLimits
    usage: QuotaUsage


class AuditRecord(BaseModel):
    """One state-changing call (DESIGN §18)."""

    time: str
    tenant: str
    key_id: str | None
    action: str
    resource: str
    status: int
    request_id: str | None


class AuditPage(BaseModel):
    items: list[AuditRecord]
    next_cursor: str | None = Field(description="pass as `cursor` for the next page; null: last")


class JobPage(BaseModel):
    """``GET /v1/jobs``: the caller's jobs, newest first."""

    items: list[Job]
    next_cursor: str | None = Field(description="pass as `cursor` for the next page; null: last")
