"""/v1/render (render and wait) and /v1/texcoords (numpy only, no worker)."""

from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import FileResponse, JSONResponse, Response
from starlette.concurrency import run_in_threadpool

from renderer.pipeline import frame_name
from renderer.render import texcoords_only
from schemas import Scene, SceneError
from schemas.camera import LookAtCamera
from schemas.frames import TimesFrames
from schemas.jobs import Job, JobStatus, ProblemDetail
from service.api.auth import Writer
from service.api.deps import Svc
from service.api.http import CacheQuery, IdempotencyKey, file_response, read_scene, use_cache
from service.api.openapi import binary, problems, scene_body
from service.core.errors import ProblemError, invalid
from service.jobs.presenters import job_path, to_job
from service.jobs.submit import submit

router = APIRouter(prefix="/v1", tags=["render"])
# a render's Idempotency-Key names a render, never a job of POST /v1/jobs: a newline, which
# no header value holds, keeps the two apart
RENDER_KEYS = "render\n"


def accepted(accept: str | None, offers: dict[str, str], default: str) -> str:
    """The offer (media type → key) the Accept header prefers; 406 if none is acceptable."""
    if not accept or not accept.strip():
        return default
    best, best_q = None, 0.0
    for part in accept.split(","):
        fields = [f.strip() for f in part.split(";")]
        media, q = fields[0].lower(), 1.0
        for f in fields[1:]:
            if f.startswith("q="):
                try:
                    q = float(f[2:])
                except ValueError:
                    q = 0.0
        if media in ("*/*", "image/*", "application/*"):
            choice = default if media == "*/*" or default.startswith(media[:-1]) else None
            if choice is None:
                choice = next((k for m, k in offers.items() if m.startswith(media[:-1])), None)
        else:
            choice = offers.get(media)
        if choice is not None and q > best_q:
            best, best_q = choice, q
    if best is None:
        raise ProblemError(406, f"can answer {', '.join(offers)}, not {accept}")
    return best


def one_frame(scene: Scene, fmt: str) -> Scene:
    """The job behind ``/v1/render``: frame 0 in ``fmt`` and nothing the answer does not
    carry — no coordinates, glb or bakes, and of a turntable only its first frame (the
    camera at frame 0's eye, no orbit)."""
    out = scene.output.model_copy(update={"formats": [fmt], "texcoords": "none", "bake": []})
    frames = TimesFrames(times=scene.times()[:1])
    update: dict[str, Any] = {"frames": frames, "output": out}
    camera = scene.camera
    if isinstance(camera, LookAtCamera) and camera.orbit is not None:
        update["camera"] = camera.model_copy(update={"eye": camera.eye_at(0), "orbit": None})
    return scene.model_copy(update=update)


def accept_header(offers: tuple[str, ...]) -> Any:
    """The Accept header a route takes, as a pattern the schema states: media ranges that
    name one of ``offers`` (or a wildcard), each with an optional q > 0."""
    ranges = sorted({o.split("/")[0] + "/*" for o in offers})  # image/* for images
    media = "|".join(re.escape(m) for m in (*offers, *ranges, "*/*"))
    item = rf"\s*({media})(\s*;\s*q=(1(\.0*)?|0\.0*[1-9][0-9]*))?\s*"
    # Stated in the schema, not enforced by FastAPI: a value outside it is a 406 (below),
    # the status RFC 9110 gives an Accept that no offer satisfies.
    return Header(
        json_schema_extra={"pattern": rf"^({item}(,{item})*)?$"},
        description=f"one of {', '.join(offers)} (or a wildcard), optionally with q; empty"
        " or absent: the default; anything else is a 406",
    )


@router.post(
    "/render",
    summary="Render frame 0 and wait for it: PNG, or EXR by Accept",
    response_class=FileResponse,
    operation_id="render",
    openapi_extra=scene_body(),
    responses={
        200: {
            "content": binary("image/png", "image/x-exr"),
            "headers": {"Location": {"schema": {"type": "string"}}},
        },
        202: {
            "model": Job,
            "description": "the wait ran out: the job goes on, see Location",
            "headers": {
                "Location": {"schema": {"type": "string"}},
                "Retry-After": {"schema": {"type": "integer"}, "description": "seconds"},
            },
        },
        **problems(406, 409, 413, 415, 422, 429, 502, 503, 507),
    },
)
async def render(
    request: Request,
    services: Svc,
    who: Writer,
    accept: Annotated[str | None, accept_header(("image/png", "image/x-exr"))] = None,
    wait_s: Annotated[
        float | None, Query(gt=0, le=3600, description="how long to wait (default: the setting)")
    ] = None,
    cache: CacheQuery = True,
    idempotency_key: IdempotencyKey = None,
) -> Response:
    fmt = accepted(accept, {"image/png": "png", "image/x-exr": "exr"}, "png")
    scene = await read_scene(request, services, who.tenant)
    row, _ = await run_in_threadpool(
        submit,
        services,
        who.tenant,
        one_frame(scene, fmt),
        kind="render",
        use_cache=use_cache(cache, request),
        idem_key=None if idempotency_key is None else f"{RENDER_KEYS}{idempotency_key}",
    )
    if not row.status.terminal and not services.pool.ready():
        raise ProblemError(503, "no worker is ready", headers={"Retry-After": "2"})
    notifier = services.store.notifier
    wake = notifier.subscribe(row.id)
    deadline = time.monotonic() + (wait_s or services.settings.render_wait_s)
    try:
        while True:
            current = services.store.get(row.id)
            if current is None:
                raise ProblemError(404, f"job {row.id} was deleted")
            if current.status.terminal:
                break
            left = deadline - time.monotonic()
            if left <= 0:
                body = to_job(current).model_dump(mode="json", by_alias=True)
                return JSONResponse(
                    body,
                    status_code=202,
                    headers={"Location": job_path(row.id), "Retry-After": "1"},
                )
            await notifier.wait(row.id, wake, min(left, 1.0))
    finally:
        notifier.unsubscribe(row.id, wake)
    if current.status == JobStatus.succeeded:
        media = "image/png" if fmt == "png" else "image/x-exr"
        response = file_response(request, services, current, frame_name(0, fmt), media)
        response.headers["Location"] = job_path(row.id)
        return response
    err = current.error or {}
    if err.get("kind") == "invalid":
        details = [ProblemDetail.model_validate(e) for e in err.get("errors") or []]
        raise ProblemError(422, "the scene cannot be rendered", errors=details, job_id=row.id)
    if current.status == JobStatus.cancelled:
        raise ProblemError(409, f"job {row.id} was cancelled", job_id=row.id)
    raise ProblemError(502, err.get("message", "the render failed"), job_id=row.id)


@router.post(
    "/texcoords",
    summary="Texture coordinates only (numpy, no GL, no worker): npz, or JSON by Accept",
    response_class=Response,
    openapi_extra=scene_body(),
    responses={
        200: {
            "content": {
                **binary("application/x-npz"),
                "application/json": {"schema": {"$ref": "#/components/schemas/Texcoords"}},
            }
        },
        **problems(406, 413, 415, 422),
    },
)
async def texcoords(
    request: Request,
    services: Svc,
    who: Writer,
    accept: Annotated[str | None, accept_header(("application/x-npz", "application/json"))] = None,
) -> Response:
    fmt = accepted(accept, {"application/x-npz": "npz", "application/json": "json"}, "npz")
    scene = await read_scene(request, services, who.tenant)

    def run() -> bytes:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"texcoords.{fmt}"
            texcoords_only(scene, path, services.settings.limits, services.assets.lookup)
            return path.read_bytes()

    try:
        data = await run_in_threadpool(run)
    except SceneError as exc:
        raise invalid(exc) from None
    media = "application/json" if fmt == "json" else "application/x-npz"
    return Response(data, media_type=media)
