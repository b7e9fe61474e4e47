"""/v1/keys (scope admin): create a key (its secret shown once), list keys, revoke one."""

from __future__ import annotations

import time
from typing import Annotated

from fastapi import APIRouter, Query, Request, Response
from fastapi import Path as PathParam
from starlette.concurrency import run_in_threadpool

from schemas.tenants import KEY_ID_PATTERN, TENANT_PATTERN, KeyCreate, KeyCreated, KeyList
from service.api.auth import Admin, new_key
from service.api.deps import Svc
from service.api.http import read_model
from service.api.openapi import json_body, problems
from service.core.errors import ProblemError
from service.jobs.presenters import key_created, key_info

router = APIRouter(prefix="/v1/keys", tags=["keys"])
KeyId = Annotated[str, PathParam(pattern=KEY_ID_PATTERN, description="a key's id")]


@router.post(
    "",
    status_code=201,
    response_model=KeyCreated,
    operation_id="create_key",
    summary="A new key for a tenant: `key` is in this answer only (stored hashed)",
    openapi_extra=json_body("KeyCreate"),
    responses=problems(413, 415, 422),
)
async def create_key(request: Request, services: Svc, who: Admin) -> KeyCreated:
    body = await read_model(request, KeyCreate)
    row, key = new_key(body.tenant, list(body.scopes), body.expires_days)
    await run_in_threadpool(services.store.add_key, row)
    request.state.resource = f"key:{row.id}"
    return key_created(row, key)


@router.get(
    "",
    response_model=KeyList,
    operation_id="list_keys",
    summary="Every key (or one tenant's), oldest first; never a secret",
)
def list_keys(
    services: Svc,
    who: Admin,
    tenant: Annotated[str | None, Query(pattern=TENANT_PATTERN)] = None,
) -> KeyList:
    return KeyList(items=[key_info(r) for r in services.store.list_keys(tenant)])


@router.delete(
    "/{key_id}",
    status_code=204,
    operation_id="revoke_key",
    summary="Revoke a key: it stops working at once, on every API process (not the key making"
    " the call: 409 — revoke it with another admin key or `texgen keys revoke`)",
    responses={
        204: {"description": "revoked"},
        **problems(404, 409),
        409: {"description": "the key making the call cannot revoke itself"},
    },
)
def revoke_key(key_id: KeyId, request: Request, services: Svc, who: Admin) -> Response:
    request.state.resource = f"key:{key_id}"
    if key_id == who.key_id:  # an admin locking itself out by accident
        raise ProblemError(409, "a key cannot revoke itself: use another admin key")
    if services.store.revoke_key(key_id, time.time()) is None:
        raise ProblemError(404, f"no key {key_id}")
    return Response(status_code=204)
