"""/healthz, /readyz, /metrics."""

from __future__ import annotations

from fastapi import APIRouter, Response
from fastapi.responses import JSONResponse
from prometheus_client import CONTENT_TYPE_LATEST

from schemas.jobs import Ready
from service.api.deps import Svc
from service.jobs import fit

router = APIRouter(tags=["health"])


@router.get(
    "/healthz",
    summary="Liveness: the API answers; `auth` says whether /v1 needs an API key (keys)",
)
def healthz(services: Svc) -> dict[str, str]:
    return {"status": "ok", "auth": services.settings.auth_mode}


@router.get(
    "/readyz",
    response_model=Ready,
    summary="200 while at least one worker is ready; every worker's state and GL renderer",
    responses={503: {"model": Ready, "description": "no worker is ready"}},
)
def readyz(services: Svc) -> JSONResponse:
    ready = services.pool.ready() and not services.pool.draining
    workers = services.pool.workers()
    if services.settings.auth_mode == "keys":  # no key is asked here: no tenant's job ids
        workers = [w.model_copy(update={"job": None}) for w in workers]
    body = Ready(
        ready=ready,
        draining=services.pool.draining,
        workers=workers,
        gl_limits=fit.limits(services),
    )
    return JSONResponse(body.model_dump(), status_code=200 if ready else 503)


@router.get(
    "/metrics",
    summary="Prometheus text exposition",
    response_class=Response,
    responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}}}},
)
def metrics(services: Svc) -> Response:
    return Response(services.metrics.exposition(), media_type=CONTENT_TYPE_LATEST)
