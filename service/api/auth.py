"""Who is calling (DESIGN §18): API keys, their scopes, and the one dependency every route
declares (``Security(caller, scopes=[...])``) — so a route cannot forget its check and the
scopes reach the OpenAPI document by themselves.

A key is ``tg_<key id>_<secret>``: 12 hex digits of id, 32 random bytes of secret (URL-safe
base64). The store keeps the id, the tenant, the scopes, the times and the sha256 of the
secret — a high-entropy secret needs no slow hash — and the secret is compared with
``hmac.compare_digest``, against a dummy digest when the id is unknown, so an unknown id costs
what a known one does. Keys are read from the store on every request (no cache), so a revoked
or expired key stops working at once on every API process."""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
import time
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request, Security
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer, SecurityScopes

from schemas.tenants import SCOPES
from service.api.deps import Svc
from service.backend.rows import KeyRow
from service.core.errors import ProblemError
from service.jobs.context import Services

LOCAL = "local"
"""The tenant of every request when auth is off."""
KEY = re.compile(r"tg_([0-9a-f]{12})_([A-Za-z0-9_-]{20,128})")
UNAUTHORIZED = "a valid API key is required: Authorization: Bearer tg_…"
_DUMMY = hashlib.sha256(b"texgen: no such key").hexdigest()

bearer = HTTPBearer(
    scheme_name="bearer",
    bearerFormat="tg_<key id>_<secret>",
    description="an API key (`texgen keys create`, or POST /v1/keys with scope admin)",
    auto_error=False,
)


@dataclass(frozen=True)
class Principal:
    """The caller: a tenant, the key it used (None with auth off) and what it may do."""

    tenant: str
    key_id: str | None
    scopes: frozenset[str]

    @property
    def admin(self) -> bool:
        return "admin" in self.scopes


LOCAL_PRINCIPAL = Principal(LOCAL, None, frozenset(SCOPES))


def digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def new_key(
    tenant: str, scopes: list[str], expires_days: float | None, now: float | None = None
) -> tuple[KeyRow, str]:
    """A new key's stored row and the key itself (shown once)."""
    now = time.time() if now is None else now
    key_id, secret = secrets.token_hex(6), secrets.token_urlsafe(32)
    row = KeyRow(
        id=key_id,
        tenant=tenant,
        scopes=tuple(dict.fromkeys(scopes)),
        created_at=now,
        expires_at=now + expires_days * 86400.0 if expires_days else None,
        revoked_at=None,
        secret_sha256=digest(secret),
    )
    return row, f"tg_{key_id}_{secret}"


def verify(services: Services, token: str) -> KeyRow | None:
    """The live key ``token`` is, or None — the same work for an unknown id, a wrong secret,
    a revoked or an expired key."""
    m = KEY.fullmatch(token)
    key_id, secret = (m.group(1), m.group(2)) if m else ("0" * 12, token)
    row = services.store.get_key(key_id) if m else None
    expected = row.secret_sha256 if row is not None else _DUMMY
    ok = hmac.compare_digest(digest(secret), expected)
    if row is None or not ok or not row.live(time.time()):
        return None
    return row


def unauthorized() -> ProblemError:
    return ProblemError(401, UNAUTHORIZED, headers={"WWW-Authenticate": "Bearer"})


def caller(
    security_scopes: SecurityScopes,
    request: Request,
    services: Svc,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
) -> Principal:
    """The route's caller: 401 without a live key, 429 over the key's rate, 403 without the
    scope the route needs. With auth off, tenant ``local`` with every scope."""
    if services.settings.auth_mode == "off":
        principal = LOCAL_PRINCIPAL
    else:
        if credentials is None or credentials.scheme.lower() != "bearer":
            raise unauthorized()
        row = verify(services, credentials.credentials)
        if row is None:
            raise unauthorized()
        principal = Principal(row.tenant, row.id, frozenset(row.scopes))
        request.state.principal = principal  # the audit names the caller, even on a 403/429
        services.rate.check(row.id)
    missing = [s for s in security_scopes.scopes if s not in principal.scopes]
    if missing:
        raise ProblemError(403, f"this key lacks the scope {missing[0]!r}")
    request.state.principal = principal
    return principal


Reader = Annotated[Principal, Security(caller, scopes=["jobs:read"])]
Writer = Annotated[Principal, Security(caller, scopes=["jobs:write"])]
Uploader = Annotated[Principal, Security(caller, scopes=["assets:write"])]
Admin = Annotated[Principal, Security(caller, scopes=["admin"])]
Hooks = Annotated[Principal, Security(caller, scopes=["webhooks"])]
Anyone = Annotated[Principal, Security(caller, scopes=[])]
