"""/v1/jobs: submit, status, events, cancel, results."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Request, Response
from fastapi import Path as PathParam
from fastapi.responses import FileResponse
from sse_starlette import EventSourceResponse, ServerSentEvent
from starlette.concurrency import run_in_threadpool

from renderer.export import GLB_FILE, USDZ_FILE
from renderer.pipeline import MASK, animation_name, frame_name
from schemas.jobs import Job, JobStatus
from schemas.output import GLB, USDZ, bake_name
from schemas.tenants import JobPage
from service import jobs
from service.auth import Principal, Reader, Writer
from service.backend import JOB_CURSOR, JobRow
from service.deps import Services, Svc
from service.http import (
    CacheQuery,
    binary,
    downloaded,
    file_response,
    problems,
    read_scene,
    scene_body,
    use_cache,
)
from service.jobs import remove, submit
from service.problems import ProblemError
from service.resources import has_mask, job_path, to_job

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])
JobId = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_-]{1,64}$", description="a job's id")]
TERMINAL_EVENTS = ("succeeded", "failed", "cancelled")
GLB_MEDIA = "model/gltf-binary"
USDZ_MEDIA = "model/vnd.usdz+zip"  # IANA's registration for USDZ


def _job_links() -> dict[str, Any]:
    """OpenAPI links from a job in a response body to the operations on it."""
    job = {"job_id": "$response.body#/id"}
    ops = {
        "GetJob": ("get_job", job),
        "JobEvents": ("job_events", job),
        "CancelJob": ("cancel_job", job),
        "DeleteJob": ("delete_job", job),
        "Report": ("report_json", job),  # every succeeded job has one; frames and
        # coordinates exist only in the formats a scene asked for, so they are not linked
    }
    return {name: {"operationId": op, "parameters": params} for name, (op, params) in ops.items()}


JOB_LINKS = _job_links()
LOCATION = {"Location": {"schema": {"type": "string"}, "description": "the job's path"}}


@router.post(
    "",
    status_code=202,
    response_model=Job,
    operation_id="create_job",
    summary="Validate a scene and queue it (or answer it from an identical succeeded job)",
    openapi_extra=scene_body(),
    responses={
        200: {
            "model": Job,
            "description": "the job made earlier with this Idempotency-Key",
            "headers": LOCATION,
            "links": JOB_LINKS,
        },
        201: {
            "model": Job,
            "description": "an identical scene has succeeded before: this job is already"
            " succeeded, sharing its files (`cached_from`)",
            "headers": LOCATION,
            "links": JOB_LINKS,
        },
        202: {"description": "queued", "headers": LOCATION, "links": JOB_LINKS},
        **problems(413, 415, 422, 429, 503),
    },
)
async def create_job(
    request: Request,
    response: Response,
    services: Svc,
    who: Writer,
    cache: CacheQuery = True,
    idempotency_key: Annotated[str | None, Header(max_length=256)] = None,
) -> Job:
    scene = await read_scene(request, services, who.tenant)
    row, created = await run_in_threadpool(
        submit,
        services,
        who.tenant,
        scene,
        use_cache=use_cache(cache, request),
        idem_key=idempotency_key,
        fault=request.headers.get("x-texgen-fault"),
    )
    if not created:
        response.status_code = 200
    else:
        response.status_code = 201 if row.cached_from else 202
    response.headers["Location"] = job_path(row.id)
    return to_job(row)


LABEL_QUERY = r"^[a-z0-9][a-z0-9_.-]{0,31}:[^\x00-\x1f\x7f]{0,64}$"


@router.get(
    "",
    response_model=JobPage,
    operation_id="list_jobs",
    summary="The caller's jobs, newest first: `limit` at a time, `next_cursor` for the next page",
    responses=problems(422),
)
def list_jobs(
    services: Svc,
    who: Reader,
    status: Annotated[JobStatus | None, Query(description="only jobs in this state")] = None,
    label: Annotated[
        str | None,
        Query(pattern=LABEL_QUERY, description="only jobs with this label, as `key:value`"),
    ] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    cursor: Annotated[
        str | None, Query(pattern=JOB_CURSOR, description="`next_cursor` of the page before")
    ] = None,
) -> JobPage:
    pair = tuple(label.split(":", 1)) if label is not None else None
    rows, nxt = services.store.tenant_jobs(
        who.tenant,
        status=status.value if status is not None else None,
        label=pair,  # type: ignore[arg-type]
        limit=limit,
        cursor=cursor,
    )
    return JobPage(items=[to_job(r) for r in rows], next_cursor=nxt)


@router.get("/{job_id}", response_model=Job, operation_id="get_job", responses=problems(404))
def get_job(job_id: JobId, services: Svc, who: Reader) -> Job:
    return to_job(jobs.get(services, who.tenant, job_id))


@router.post(
    "/{job_id}/cancel",
    response_model=Job,
    operation_id="cancel_job",
    summary="Cancel: a queued job at once, a running one before its next frame; the job stays",
    responses={
        202: {"model": Job, "description": "the job is running: it stops before its next frame"},
        **problems(404, 409),
    },
)
def cancel_job(job_id: JobId, services: Svc, who: Writer, response: Response) -> Job:
    row = jobs.get(services, who.tenant, job_id)
    if row.status in (JobStatus.succeeded, JobStatus.failed):
        raise ProblemError(409, f"job {job_id} has already {row.status.value}")
    row = jobs.cancel(services, row)
    if row.status == JobStatus.running:
        response.status_code = 202
    return to_job(row)


@router.delete(
    "/{job_id}",
    status_code=204,
    operation_id="delete_job",
    summary="Delete the job (cancelled first if it is still active) and its results",
    responses={204: {"description": "deleted: the job and its results are gone"}, **problems(404)},
)
def delete_job(job_id: JobId, services: Svc, who: Writer) -> Response:
    row = jobs.get(services, who.tenant, job_id)
    if not row.status.terminal:
        jobs.cancel(services, row)
    remove(services.store, services.results, job_id)
    return Response(status_code=204)


EVENT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "description": "one Server-Sent Event: `event` names it, `data` is a JSON object (the"
    " status, progress or error), `id` its sequence number (for Last-Event-ID)",
    "properties": {
        "event": {"type": "string", "enum": ["queued", "running", "progress", *TERMINAL_EVENTS]},
        "data": {"type": "string", "contentMediaType": "application/json"},
        "id": {"type": "string", "pattern": "^[0-9]+$"},
        "retry": {"type": "integer"},
    },
    "required": ["event", "data", "id"],
}


@router.get(
    "/{job_id}/events",
    operation_id="job_events",
    summary="Server-Sent Events: progress, then the final state (resumable: Last-Event-ID;"
    " a resume point at or past the final event closes at once)",
    response_class=EventSourceResponse,
    responses={
        200: {"content": {"text/event-stream": {"schema": EVENT_SCHEMA}}},
        **problems(404),
    },
)
async def job_events(
    job_id: JobId,
    services: Svc,
    who: Reader,
    last_event_id: Annotated[str | None, Header()] = None,
) -> EventSourceResponse:
    jobs.get(services, who.tenant, job_id)
    try:
        after = max(0, int(last_event_id)) if last_event_id else 0
    except ValueError:
        after = 0

    notifier = services.store.notifier

    async def stream() -> AsyncIterator[ServerSentEvent]:
        seq = after
        wake = notifier.subscribe(job_id)
        try:
            while True:
                for ev in services.store.events_after(job_id, seq):
                    seq = ev.seq
                    yield ServerSentEvent(data=json.dumps(ev.data), event=ev.event, id=str(seq))
                    if ev.event in TERMINAL_EVENTS:
                        return
                row = services.store.get(job_id)
                if services.closing or row is None:
                    return
                if row.status.terminal and not services.store.events_after(job_id, seq):
                    return  # resumed at or past the final event: nothing more will come
                await notifier.wait(job_id, wake, 1.0)
        finally:
            notifier.unsubscribe(job_id, wake)

    return EventSourceResponse(stream(), ping=10)


def succeeded_row(services: Services, who: Principal, job_id: str) -> JobRow:
    """The caller's job, if it has succeeded: 404 if there is none, 409 before it has
    succeeded."""
    row = jobs.get(services, who.tenant, job_id)
    if row.status != JobStatus.succeeded:
        raise ProblemError(
            409, f"job {job_id} is {row.status.value}: results exist once it has succeeded"
        )
    return row


def result_file(
    request: Request,
    services: Services,
    who: Principal,
    job_id: str,
    name: str,
    media: str,
    filename: str | None = None,
) -> Response:
    """A succeeded job's file: 409 before it has succeeded, 404 if it has no such file."""
    row = succeeded_row(services, who, job_id)
    return file_response(request, services, row, name, media, filename)


def _frame(
    request: Request, services: Services, who: Principal, job_id: str, n: int, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    if fmt not in row.formats:
        # the job exists and has succeeded; what it was asked to make conflicts: 409
        raise ProblemError(409, f"job {job_id} was not asked for {fmt} frames")
    if n >= row.frames_total:
        raise ProblemError(
            404, f"job {job_id} has {row.frames_total} frames (0 to {row.frames_total - 1})"
        )
    media = "image/png" if fmt == "png" else "image/x-exr"
    return file_response(request, services, row, frame_name(n, fmt), media)


FrameNo = Annotated[int, PathParam(ge=0, le=1_000_000, description="frame index, from 0")]


@router.get(
    "/{job_id}/frames/{n}.png",
    response_class=FileResponse,
    operation_id="frame_png",
    responses=downloaded(binary("image/png")),
)
def frame_png(job_id: JobId, n: FrameNo, services: Svc, who: Reader, request: Request) -> Response:
    return _frame(request, services, who, job_id, n, "png")


@router.get(
    "/{job_id}/frames/{n}.exr",
    response_class=FileResponse,
    operation_id="frame_exr",
    responses=downloaded(binary("image/x-exr")),
)
def frame_exr(job_id: JobId, n: FrameNo, services: Svc, who: Reader, request: Request) -> Response:
    return _frame(request, services, who, job_id, n, "exr")


def _animation(
    request: Request, services: Services, who: Principal, job_id: str, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    if fmt not in row.formats:
        raise ProblemError(409, f"job {job_id} was not asked for {fmt} (output.formats)")
    return file_response(request, services, row, animation_name(fmt), f"image/{fmt}")


@router.get(
    "/{job_id}/frames.webp",
    response_class=FileResponse,
    operation_id="animation_webp",
    summary="Every frame in one animated WebP (lossless), when output.formats asks for webp",
    responses=downloaded(binary("image/webp")),
)
def animation_webp(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _animation(request, services, who, job_id, "webp")


@router.get(
    "/{job_id}/frames.gif",
    response_class=FileResponse,
    operation_id="animation_gif",
    summary="Every frame in one animated GIF, when output.formats asks for gif",
    responses=downloaded(binary("image/gif")),
)
def animation_gif(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _animation(request, services, who, job_id, "gif")


@router.get(
    "/{job_id}/texcoords.npz",
    response_class=FileResponse,
    operation_id="texcoords_npz",
    responses=downloaded(binary("application/x-npz")),
)
def texcoords_npz(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _texcoords(request, services, who, job_id, "npz")


@router.get(
    "/{job_id}/texcoords.json",
    response_class=FileResponse,
    operation_id="texcoords_json",
    responses=downloaded({"application/json": {"schema": {"type": "object"}}}),
)
def texcoords_json(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _texcoords(request, services, who, job_id, "json")


def _texcoords(
    request: Request, services: Services, who: Principal, job_id: str, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    if row.texcoords != fmt:
        asked = "no coordinates" if row.texcoords == "none" else f"{row.texcoords} coordinates"
        raise ProblemError(409, f"job {job_id} was asked for {asked} (output.texcoords)")
    if fmt == "npz":
        name, media = "texcoords.npz", "application/x-npz"
        return file_response(request, services, row, name, media, name)
    return file_response(request, services, row, "texcoords.json", "application/json")


@router.get(
    "/{job_id}/mask.png",
    response_class=FileResponse,
    summary="Each layer's validity at each pixel of frame 0, when the scene asked for it"
    " (report.mask): bit i of red, green, blue = layer i valid; alpha = covered",
    operation_id="mask_png",
    responses=downloaded(binary("image/png")),
)
def mask_png(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    row = succeeded_row(services, who, job_id)
    if not has_mask(row):
        raise ProblemError(409, f"job {job_id} was not asked for a mask (report.mask)")
    return file_response(request, services, row, MASK, "image/png")


@router.get(
    "/{job_id}/scene.glb",
    response_class=FileResponse,
    summary="The scene as glTF (binary), when output.formats asks for glb: the mesh in the"
    " export's vertex order, each layer as glTF carries it (KHR_texture_transform,"
    " KHR_animation_pointer, baked uv sets, _TEXGEN_* attributes), the camera, the projectors",
    operation_id="scene_glb",
    responses=downloaded(binary(GLB_MEDIA)),
)
def scene_glb(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    row = succeeded_row(services, who, job_id)
    if GLB not in row.formats:
        raise ProblemError(409, f"job {job_id} was not asked for glb (output.formats)")
    return file_response(request, services, row, GLB_FILE, GLB_MEDIA, GLB_FILE)


@router.get(
    "/{job_id}/scene.usdz",
    response_class=FileResponse,
    summary="The scene as USD (a usdz package), when output.formats asks for usdz: the mesh in"
    " the export's vertex order with primvars:st, each layer as USD carries it"
    " (UsdTransform2d with time samples, baked st_i, texgen_strq_i, texgen_dir_i), the camera,"
    " the projectors, an equirect environment as a DomeLight (DESIGN §26)",
    operation_id="scene_usdz",
    responses=downloaded(binary(USDZ_MEDIA)),
)
def scene_usdz(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    row = succeeded_row(services, who, job_id)
    if USDZ not in row.formats:
        raise ProblemError(409, f"job {job_id} was not asked for usdz (output.formats)")
    return file_response(request, services, row, USDZ_FILE, USDZ_MEDIA, USDZ_FILE)


LayerNo = Annotated[int, PathParam(ge=0, le=1_000_000, description="the layer baked")]


def _bake(
    request: Request, services: Services, who: Principal, job_id: str, i: int, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    name = bake_name(i, fmt)
    if name not in row.digests:
        raise ProblemError(
            409, f"job {job_id} was not asked to bake layer {i} as {fmt} (output.bake)"
        )
    media = "image/png" if fmt == "png" else "image/x-exr"
    return file_response(request, services, row, name, media, name)


@router.get(
    "/{job_id}/bake_layer{i}.png",
    response_class=FileResponse,
    operation_id="bake_png",
    summary="Layer i baked into the mesh's UV space (output.bake, DESIGN §14)",
    responses=downloaded(binary("image/png")),
)
def bake_png(job_id: JobId, i: LayerNo, services: Svc, who: Reader, request: Request) -> Response:
    return _bake(request, services, who, job_id, i, "png")


@router.get(
    "/{job_id}/bake_layer{i}.exr",
    response_class=FileResponse,
    operation_id="bake_exr",
    summary="Layer i baked into the mesh's UV space (output.bake, DESIGN §14), as EXR",
    responses=downloaded(binary("image/x-exr")),
)
def bake_exr(job_id: JobId, i: LayerNo, services: Svc, who: Reader, request: Request) -> Response:
    return _bake(request, services, who, job_id, i, "exr")


@router.get(
    "/{job_id}/report.json",
    response_class=FileResponse,
    summary="The report of the render that made the job's files: timings, work counters, GL"
    " renderer, per-layer QA",
    operation_id="report_json",
    responses=downloaded({"application/json": {"schema": {"type": "object"}}}),
)
def report_json(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return result_file(request, services, who, job_id, "report.json", "application/json")
