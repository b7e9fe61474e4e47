"""/v1/quota (the caller's limits and usage), /v1/tenants/{t}/quota (admin: override a
tenant's limits) and /v1/audit (the state-changing calls; admin: any tenant's)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi import Path as PathParam
from starlette.concurrency import run_in_threadpool

from schemas.tenants import TENANT_PATTERN, AuditPage, AuditRecord, Quota, QuotaLimits
from service.api.auth import Admin, Anyone
from service.api.deps import Svc
from service.api.http import read_model
from service.api.openapi import json_body, problems
from service.backend.rows import AUDIT_CURSOR
from service.core.errors import ProblemError
from service.jobs import quotas
from service.jobs.context import Services
from service.jobs.presenters import iso

router = APIRouter(prefix="/v1", tags=["tenants"])
Tenant = Annotated[str, PathParam(pattern=TENANT_PATTERN, description="a tenant")]


def quota(services: Services, tenant: str) -> Quota:
    return Quota(
        tenant=tenant,
        limits=quotas.limits_for(services, tenant),
        usage=quotas.usage(services, tenant),
    )


@router.get(
    "/quota",
    response_model=Quota,
    operation_id="get_quota",
    summary="The caller's quotas (null: no limit) and what it uses of them now",
)
def get_quota(services: Svc, who: Anyone) -> Quota:
    return quota(services, who.tenant)


@router.put(
    "/tenants/{tenant}/quota",
    response_model=Quota,
    operation_id="set_quota",
    summary="Override a tenant's quotas (admin); a null field takes the service's default",
    openapi_extra=json_body("QuotaLimits"),
    responses=problems(413, 415, 422),
)
async def set_quota(tenant: Tenant, request: Request, services: Svc, who: Admin) -> Quota:
    body = await read_model(request, QuotaLimits)
    await run_in_threadpool(services.store.set_quota, tenant, body.model_dump())
    return await run_in_threadpool(quota, services, tenant)


@router.get(
    "/audit",
    response_model=AuditPage,
    operation_id="list_audit",
    summary="State-changing calls, newest first: the caller's tenant's (scope jobs:read; admin:"
    " `tenant`, or every tenant's without it)",
    responses=problems(403, 422),
)
def list_audit(
    services: Svc,
    who: Anyone,
    tenant: Annotated[str | None, Query(pattern=TENANT_PATTERN)] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    cursor: Annotated[
        str | None, Query(pattern=AUDIT_CURSOR, description="`next_cursor` of the page before")
    ] = None,
) -> AuditPage:
    if not who.admin and "jobs:read" not in who.scopes:
        raise ProblemError(403, "this key lacks the scope 'jobs:read'")
    if tenant is not None and tenant != who.tenant and not who.admin:
        raise ProblemError(403, "another tenant's audit needs the scope 'admin'")
    scope = tenant if tenant is not None else (None if who.admin else who.tenant)
    items, nxt = services.store.audit_page(scope, limit, cursor)
    records = [AuditRecord(**{**r, "time": iso(r["time"])}) for r in items]
    return AuditPage(items=records, next_cursor=nxt)
