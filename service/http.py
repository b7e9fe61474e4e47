"""HTTP helpers the routes share: reading a scene from a request, file responses, OpenAPI
fragments (examples, problems, binary alternatives)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Annotated, Any, TypeVar

from fastapi import Query, Request, Response
from fastapi.responses import FileResponse, RedirectResponse, StreamingResponse
from pydantic import BaseModel, ValidationError
from starlette.concurrency import run_in_threadpool

from renderer import example_scenes
from schemas import FieldError, Scene, SceneError, parse_scene_json
from schemas.errors import from_validation_error
from schemas.jobs import ProblemDetail
from schemas.strict_json import check_unique_keys
from service.backend import JobRow
from service.deps import Services
from service.problems import ProblemError, invalid

JSON_TYPES = ("application/json", "application/scene+json")


def check_json(request: Request) -> None:
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if ctype not in JSON_TYPES:
        raise ProblemError(415, f"the body must be application/json, not {ctype or 'unspecified'}")


def _parse(body: bytes, services: Services, tenant: str) -> Scene:
    """Validate the body exactly as a worker will (strict JSON, this service's limits), check
    that the assets it names exist, and decode every byte it carries or names."""
    try:
        scene = parse_scene_json(body, services.settings.limits)
    except SceneError as exc:
        raise invalid(exc) from None
    check_scene(scene, services, tenant)
    return scene


def check_scene(
    scene: Scene, services: Services, tenant: str, *, prefix: str = "", cell: str = ""
) -> None:
    """The assets a valid scene names exist and are ``tenant``'s (another tenant's upload is
    answered as no asset), and every byte it carries or names decodes: else a 422 whose
    pointers are ``prefix`` + the scene's (a sweep's cells: ``/scene``)."""
    from renderer.inputs import check_inputs

    where = f"in the cell {cell}: " if cell else ""
    if scene.knobs().software_anisotropy == "driver" and not services.settings.driver_anisotropy:
        raise ProblemError(
            422,
            "the scene asks for the driver's anisotropic filter",
            errors=[
                ProblemDetail(
                    pointer=prefix + "/quality/software_anisotropy",
                    message=f"{where}the driver's anisotropic filter is off on this service:"
                    " on a software rasteriser it costs minutes a frame (an operator whose"
                    " workers have GPUs turns it on: TEXGEN_DRIVER_ANISOTROPY=1)",
                )
            ],
        )
    missing = [
        ProblemDetail(
            pointer=prefix + ptr,
            message=f"{where}no asset {asset_id}: upload it to /v1/assets first",
        )
        for ptr, asset_id in scene.asset_refs()
        if services.store.tenant_asset(tenant, asset_id) is None
        or services.assets.info(asset_id) is None
    ]
    if missing:
        raise ProblemError(422, "the scene names assets that do not exist", errors=missing)
    try:
        check_inputs(scene, services.settings.limits, services.assets.lookup)
    except SceneError as exc:
        raise invalid(
            SceneError([FieldError(prefix + e.pointer, where + e.message) for e in exc.errors])
        ) from None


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
    return await run_in_threadpool(_parse, body, services, tenant)


def examples() -> dict[str, Any]:
    out = {}
    for name in example_scenes.names():
        text = example_scenes.text(name)
        out[name] = {"summary": f"the {name} example", "value": json.loads(text)}
    return out


def json_body(model: str) -> dict[str, Any]:
    """``openapi_extra`` for a route that reads a JSON body of ``model`` itself."""
    schema = {"$ref": f"#/components/schemas/{model}"}
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": schema}}}}


def scene_body() -> dict[str, Any]:
    return {
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {
                    "schema": {"$ref": "#/components/schemas/Scene"},
                    "examples": examples(),
                }
            },
        }
    }


def problems(*codes: int) -> dict[int | str, dict[str, Any]]:
    """Error responses for the OpenAPI document (their content is set to problem+json)."""
    text = {
        401: "no key, or not a live one (unknown, revoked or expired)",
        403: "the key lacks the scope this needs",
        404: "no such job, frame or asset",
        406: "the Accept header asks for a type this route cannot give",
        409: "the job has not succeeded, was not asked for that output, or has finished and"
        " cannot be cancelled",
        413: "the body is over the size limit",
        415: "the body's content type is not accepted",
        422: "invalid input: `errors` names each field by JSON pointer",
        429: "the queue is full, or a quota (type …quota-exceeded) or the key's rate limit is"
        " reached: retry after `Retry-After` seconds where it is given",
        502: "the job's worker crashed on every attempt",
        503: "no worker is ready, or the service is draining",
        504: "the job did not finish in time; it goes on (see `job_id`)",
    }
    out: dict[int | str, dict[str, Any]] = {}
    for c in codes:
        entry: dict[str, Any] = {"description": text[c]}
        if c in (429, 503):
            entry["headers"] = {
                "Retry-After": {"schema": {"type": "integer"}, "description": "seconds"}
            }
        out[c] = entry
    return out


ImmutableHeaders: dict[str, Any] = {
    "ETag": {"schema": {"type": "string"}, "description": "the file's sha256, quoted"},
    "Cache-Control": {
        "schema": {"type": "string"},
        "description": "immutable: results never change",
    },
}


CacheQuery = Annotated[
    bool,
    Query(
        description="false renders even when an identical scene has succeeded before"
        " (as does the request header Cache-Control: no-cache)"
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


OCTET = "application/octet-stream"
BINARY: dict[str, Any] = {"schema": {"type": "string", "format": "binary"}}


def binary(*media: str) -> dict[str, Any]:
    """Binary response content: each media type, then ``application/octet-stream`` (also
    served, with ``Accept: application/octet-stream``), which generated clients that know
    only that binary type (openapi-python-client) keep as bytes."""
    return {**dict.fromkeys(media, BINARY), OCTET: BINARY}


def downloaded(media: dict[str, Any]) -> dict[int | str, dict[str, Any]]:
    """The responses of a result download: the file (with ETag), 304, 404, 409."""
    return {
        200: {"content": media, "headers": ImmutableHeaders},
        304: {
            "description": "If-None-Match matched: the copy you have is current",
            "headers": ImmutableHeaders,
        },
        307: {
            "description": "results in a bucket and TEXGEN_PRESIGN_S set: the file is at a URL"
            " presigned for that many seconds",
            "headers": {"Location": {"schema": {"type": "string"}}},
        },
        **problems(404, 409),
    }
