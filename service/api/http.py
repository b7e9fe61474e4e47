"""HTTP helpers the routes share: reading a body or a scene from a request, the job-id path
parameter, the cache query, file responses (the OpenAPI fragments: ``openapi``)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated, Any, TypeVar

from fastapi import Header, Query, Request, Response
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, RedirectResponse, StreamingResponse
from pydantic import BaseModel, ValidationError
from starlette.concurrency import run_in_threadpool

from schemas import Scene, SceneError
from schemas.errors import from_validation_error
from schemas.strict_json import check_unique_keys
from service.api.openapi import OCTET
from service.backend.rows import JobRow
from service.core.errors import ProblemError, invalid
from service.jobs.context import Services
from service.jobs.scenes import parse

JSON_TYPES = ("application/json", "application/scene+json")
JobId = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_-]{1,64}$", description="a job's id")]


def check_json(request: Request) -> None:
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if ctype not in JSON_TYPES:
        raise ProblemError(415, f"the body must be application/json, not {ctype or 'unspecified'}")


M = TypeVar("M", bound=BaseModel)


async def read_model(request: Request, model: type[M]) -> M:
    """A JSON body (each key once per object) as ``model``: else 415, or 422 naming each bad
    field by its pointer."""
    check_json(request)
    body = await request.body()
    try:
        check_unique_keys(body)
        return model.model_validate_json(body)
    except SceneError as exc:
        raise invalid(exc, "the request") from None
    except ValidationError as exc:
        raise invalid(from_validation_error(exc), "the request") from None


async def read_scene(request: Request, services: Services, tenant: str) -> Scene:
    """The request's scene, validated against this service's limits, the assets it names
    checked to be ``tenant``'s."""
    check_json(request)
    body = await request.body()
    return await run_in_threadpool(parse, body, services, tenant)


CacheQuery = Annotated[
    bool,
    Query(
        description="false renders even when an identical scene has succeeded before"
        " (as does the request header Cache-Control: no-cache)"
    ),
]


IdempotencyKey = Annotated[
    str | None,
    Header(
        max_length=256,
        description="a retry with the same key and body answers what the first request made"
        " (its job, its sweep) instead of making another",
    ),
]


def use_cache(cache: bool, request: Request) -> bool:
    directives = request.headers.get("cache-control", "").lower()
    return cache and "no-cache" not in directives and "no-store" not in directives


IMMUTABLE = "public, max-age=31536000, immutable"
PRIVATE = "private, max-age=31536000, immutable"  # with keys (DESIGN §18): this client only


def _matches(if_none_match: str, etag: str) -> bool:
    tags = [t.strip().removeprefix("W/") for t in if_none_match.split(",")]
    return "*" in tags or etag in tags


def file_response(
    request: Request,
    services: Services,
    row: JobRow,
    name: str,
    media: str,
    filename: str | None = None,
) -> Response:
    """A result file, from the directory the job's files live in (its own, or its cache
    source's), with its sha256 as ETag; ``If-None-Match`` that matches is a 304."""
    results = services.results
    accept = request.headers.get("accept", "")
    if OCTET in accept and media not in accept:  # the generic binary type, when asked for
        media = OCTET
    digest = row.digests.get(name)
    # with keys a download is the tenant's: no shared cache (a proxy, a CDN) may keep it
    keyed = services.settings.auth_mode == "keys"
    headers = {"Cache-Control": PRIVATE if keyed else IMMUTABLE}
    if keyed:
        headers["Vary"] = "Authorization"
    if digest:
        headers["ETag"] = f'"{digest}"'
        inm = request.headers.get("if-none-match")
        if inm and _matches(inm, headers["ETag"]):
            return Response(status_code=304, headers=headers)
    if name not in row.digests and row.attempt:  # only what the manifest lists (DESIGN §20)
        raise ProblemError(404, f"job {row.id} has no {name}")
    path = results.local_path(row.files, row.attempt, name)
    if path is not None:
        return FileResponse(path, media_type=media, filename=filename, headers=headers)
    if results.local:
        raise ProblemError(404, f"job {row.id} has no {name}")
    presign = services.settings.presign_s
    if presign:
        url = results.presigned(row.files, row.attempt, name, presign)
        if url is not None:
            return RedirectResponse(url, status_code=307, headers={"Cache-Control": "no-store"})
    return streamed(lambda: results.open(row.files, row.attempt, name), media, headers)


def streamed(opener: Any, media: str, headers: dict[str, str]) -> Response:
    """A file of a bucket, streamed in 1 MiB blocks; 404 when it is not there."""
    try:
        f = opener()
    except FileNotFoundError:
        raise ProblemError(404, "no such file") from None

    def chunks() -> Iterator[bytes]:
        with f:
            while block := f.read(1 << 20):
                yield block

    return StreamingResponse(chunks(), media_type=media, headers=headers)
