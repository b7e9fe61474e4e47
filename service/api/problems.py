"""Every error as ``application/problem+json`` (RFC 9457)."""

from __future__ import annotations

import logging
import re
import sqlite3
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from schemas import SceneError
from schemas.errors import pointer
from schemas.jobs import Problem, ProblemDetail
from service.core.errors import ProblemError, invalid
from service.files.space import out_of_space
from service.jobs.quotas import FULL_RETRY_S, INSUFFICIENT_STORAGE

log = logging.getLogger("texgen.http")
PROBLEM = "application/problem+json"


def problem_response(
    status: int,
    detail: str | None,
    request: Request,
    *,
    errors: list[ProblemDetail] | None = None,
    headers: dict[str, str] | None = None,
    job_id: str | None = None,
    type: str = "about:blank",
    quota: str | None = None,
) -> JSONResponse:
    body = Problem(
        type=type,
        quota=quota,
        title=HTTPStatus(status).phrase,
        status=status,
        detail=detail,
        instance=request.url.path,
        errors=errors,
        job_id=job_id,
    )
    return JSONResponse(
        body.model_dump(exclude_none=True, by_alias=True),
        status_code=status,
        media_type=PROBLEM,
        headers=headers,
    )


def _param_errors(exc: RequestValidationError) -> list[ProblemDetail]:
    out = []
    for err in exc.errors():
        loc: tuple[Any, ...] = tuple(err.get("loc", ()))
        where = loc[0] if loc and loc[0] in ("body", "query", "path", "header") else "body"
        rest = [p for p in loc[1:] if isinstance(p, str | int)] if loc else []
        out.append(
            ProblemDetail(pointer=pointer(rest), message=str(err.get("msg")), **{"in": where})
        )
    return out


def allowed_methods(app: FastAPI, request: Request) -> list[str]:
    """Every method the API document lists for this path. Starlette's 405 names only the
    first matching route's methods; a path served by several routes (GET and DELETE on a
    job) needs them all in ``Allow``, exactly as documented."""
    methods: set[str] = set()
    for template, ops in app.openapi().get("paths", {}).items():
        parts = re.split(r"(\{[^}]+\})", template)
        pattern = "".join("[^/]+" if p.startswith("{") else re.escape(p) for p in parts)
        if re.fullmatch(pattern, request.url.path):
            methods.update(m.upper() for m in ops)
    return sorted(methods)


def _full(request: Request, exc: Exception) -> JSONResponse:
    """A write that found the disk full (DESIGN §28): 507, retry later (or free space)."""
    log.warning("disk full: %s", exc)
    return problem_response(
        507,
        "the disk is full; delete jobs or assets, or retry later",
        request,
        headers={"Retry-After": str(FULL_RETRY_S)},
        type=INSUFFICIENT_STORAGE,
    )


def install(app: FastAPI) -> None:
    """Every error a request can meet, answered as a problem."""
    _install_own(app)
    _install_stores(app)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error")
        return problem_response(500, "an unexpected error; it has been logged", request)


def _install_own(app: FastAPI) -> None:
    """Ours (``ProblemError``, an invalid scene) and the framework's (invalid parameters, an
    HTTP error)."""

    @app.exception_handler(ProblemError)
    async def _problem(request: Request, exc: ProblemError) -> JSONResponse:
        return problem_response(
            exc.status,
            exc.detail,
            request,
            errors=exc.errors,
            headers=exc.headers,
            job_id=exc.job_id,
            type=exc.type,
            quota=exc.quota,
        )

    @app.exception_handler(SceneError)
    async def _scene(request: Request, exc: SceneError) -> JSONResponse:
        p = invalid(exc)
        return problem_response(422, p.detail, request, errors=p.errors)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return problem_response(
            422, "the request's parameters are invalid", request, errors=_param_errors(exc)
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail if isinstance(exc.detail, str) else None
        headers = dict(exc.headers) if exc.headers else None
        if exc.status_code == 405:
            headers = {**(headers or {}), "Allow": ", ".join(allowed_methods(app, request))}
        return problem_response(exc.status_code, detail, request, headers=headers)


def _install_stores(app: FastAPI) -> None:
    """A store that is away: the job store (Redis), a result or asset store (a bucket)."""
    try:
        from kombu.exceptions import OperationalError as BrokerDown
        from redis.exceptions import ConnectionError as RedisDown
        from redis.exceptions import TimeoutError as RedisSlow

        @app.exception_handler(RedisDown)
        @app.exception_handler(RedisSlow)
        @app.exception_handler(BrokerDown)  # Celery's publish when Redis is away
        async def _store_down(request: Request, exc: Exception) -> JSONResponse:
            log.warning("job store unreachable: %s", exc)
            return problem_response(
                503,
                "the job store (Redis) is unreachable; retry",
                request,
                headers={"Retry-After": "2"},
            )
    except ImportError:  # redis and kombu are only needed by the distributed back-end
        pass

    async def _store_away(request: Request, exc: Exception) -> JSONResponse:
        if isinstance(exc, FileNotFoundError):  # a file gone between a check and a read
            return problem_response(404, "no such file", request)
        if out_of_space(exc):
            return _full(request, exc)
        log.warning("result or asset store failed: %s", exc)  # the detail: in the log only
        return problem_response(
            503, "the result or asset store failed; retry", request, headers={"Retry-After": "5"}
        )

    # a store (a bucket, DESIGN §20) that is away or refuses: the client may retry, a 503
    app.add_exception_handler(OSError, _store_away)

    async def _sqlite(request: Request, exc: Exception) -> JSONResponse:
        if out_of_space(exc):  # the job store could not commit: its reserve is spent now
            return _full(request, exc)
        log.error("job store failed: %s", exc)
        return problem_response(
            503, "the job store failed; retry", request, headers={"Retry-After": "2"}
        )

    app.add_exception_handler(sqlite3.OperationalError, _sqlite)
    try:
        from botocore.exceptions import BotoCoreError, ClientError

        app.add_exception_handler(BotoCoreError, _store_away)
        app.add_exception_handler(ClientError, _store_away)
    except ImportError:  # s3fs (and botocore) only matter for a bucket
        pass
