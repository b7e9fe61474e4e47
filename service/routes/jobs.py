"""/v1/jobs: submit, status, events, cancel, results."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator, Iterator
from typing import Annotated, Any

from fastapi import APIRouter, Header, Request, Response
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, StreamingResponse
from sse_starlette import EventSourceResponse, ServerSentEvent

from renderer.render import frame_name
from schemas import Scene
from schemas.jobs import Job, JobStatus
from service.deps import Services, Svc
from service.problems import ProblemError
from service.resources import job_path, to_job
from service.routes.common import problems, read_scene, retry_after, scene_body, scene_hash
from service.store import IdempotencyConflictError, JobRow

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])
JobId = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_-]{1,64}$", description="a job's id")]
FAULTS = ("crash", "segfault", "hang", "slow")
TERMINAL_EVENTS = ("succeeded", "failed", "cancelled")


def submit(
    services: Services,
    scene: Scene,
    *,
    kind: str = "job",
    idem_key: str | None = None,
    fault: str | None = None,
) -> tuple[JobRow, bool]:
    """Enqueue a validated scene; 429 when the queue is full, 503 while draining."""
    if services.closing or services.pool.draining:
        raise ProblemError(503, "the service is shutting down", headers={"Retry-After": "5"})
    if services.store.queued() >= services.settings.queue_capacity:
        raise ProblemError(
            429,
            f"the queue holds {services.settings.queue_capacity} jobs, its capacity",
            headers={"Retry-After": retry_after(services)},
        )
    try:
        made = services.store.create(
            kind=kind,
            scene=scene.model_dump_json(),
            body_hash=scene_hash(scene),
            frames_total=len(scene.times()),
            formats=list(scene.output.formats),
            texcoords=scene.output.texcoords,
            idem_key=idem_key,
            fault=fault if fault in FAULTS and services.settings.fault_injection else None,
        )
    except IdempotencyConflictError:
        raise ProblemError(
            422,
            "this Idempotency-Key was used with a different scene",
            errors=[],
        ) from None
    services.pool.enqueue(made[0].id)
    return made


def get_row(services: Services, job_id: str) -> JobRow:
    row = services.store.get(job_id)
    if row is None:
        raise ProblemError(404, f"no job {job_id}")
    return row


@router.post(
    "",
    status_code=202,
    response_model=Job,
    summary="Validate a scene and queue it",
    openapi_extra=scene_body(),
    responses={
        200: {"model": Job, "description": "the job made earlier with this Idempotency-Key"},
        202: {"headers": {"Location": {"schema": {"type": "string"}}}},
        **problems(413, 415, 422, 429, 503),
    },
)
async def create_job(
    request: Request,
    response: Response,
    services: Svc,
    idempotency_key: Annotated[str | None, Header(max_length=256)] = None,
) -> Job:
    scene = await read_scene(request, services)
    row, created = submit(
        services, scene, idem_key=idempotency_key, fault=request.headers.get("x-texgen-fault")
    )
    response.status_code = 202 if created else 200
    response.headers["Location"] = job_path(row.id)
    return to_job(row)


@router.get("/{job_id}", response_model=Job, responses=problems(404))
def get_job(job_id: JobId, services: Svc) -> Job:
    return to_job(get_row(services, job_id))


@router.delete(
    "/{job_id}",
    response_model=Job,
    summary="Cancel: a queued job at once, a running one before its next frame",
    responses={202: {"model": Job, "description": "cancel requested"}, **problems(404, 409)},
)
def cancel_job(job_id: JobId, services: Svc, response: Response) -> Job:
    row = get_row(services, job_id)
    if row.status in (JobStatus.succeeded, JobStatus.failed):
        raise ProblemError(409, f"job {job_id} has already {row.status.value}")
    row = services.store.request_cancel(job_id) or row
    if row.status == JobStatus.running:
        services.pool.cancel(job_id)
        response.status_code = 202
    return to_job(row)


@router.get(
    "/{job_id}/events",
    summary="Server-Sent Events: progress, then the final state (resumable: Last-Event-ID)",
    response_class=EventSourceResponse,
    responses={
        200: {"content": {"text/event-stream": {"schema": {"type": "string"}}}},
        **problems(404),
    },
)
async def job_events(
    job_id: JobId,
    services: Svc,
    last_event_id: Annotated[str | None, Header()] = None,
) -> EventSourceResponse:
    get_row(services, job_id)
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
                if services.closing or services.store.get(job_id) is None:
                    return
                await notifier.wait(job_id, wake, 1.0)
        finally:
            notifier.unsubscribe(job_id, wake)

    return EventSourceResponse(stream(), ping=10)


def succeeded_row(services: Services, job_id: str) -> JobRow:
    """The job, if it has succeeded: 404 if there is none, 409 before it has succeeded."""
    row = get_row(services, job_id)
    if row.status != JobStatus.succeeded:
        raise ProblemError(
            409, f"job {job_id} is {row.status.value}: results exist once it has succeeded"
        )
    return row


def result_file(
    services: Services, job_id: str, name: str, media: str, filename: str | None = None
) -> Response:
    """A succeeded job's file: 409 before it has succeeded, 404 if it has no such file."""
    succeeded_row(services, job_id)
    return file_response(services, job_id, name, media, filename)


def file_response(
    services: Services, job_id: str, name: str, media: str, filename: str | None = None
) -> Response:
    results = services.results
    path = results.local_path(job_id, name)
    if path is not None:
        return FileResponse(path, media_type=media, filename=filename)
    if results.local or not results.exists(job_id, name):
        raise ProblemError(404, f"job {job_id} has no {name}")

    def chunks() -> Iterator[bytes]:
        with results.open(job_id, name) as f:
            while block := f.read(1 << 20):
                yield block

    return StreamingResponse(chunks(), media_type=media)


def _frame(services: Services, job_id: str, n: int, fmt: str) -> Response:
    row = succeeded_row(services, job_id)
    if fmt not in row.formats:
        raise ProblemError(404, f"job {job_id} was not asked for {fmt} frames")
    if n >= row.frames_total:
        raise ProblemError(
            404, f"job {job_id} has {row.frames_total} frames (0 to {row.frames_total - 1})"
        )
    media = "image/png" if fmt == "png" else "image/x-exr"
    return file_response(services, job_id, frame_name(n, fmt), media)


FrameNo = Annotated[int, PathParam(ge=0, le=1_000_000, description="frame index, from 0")]
BINARY: dict[str, Any] = {"schema": {"type": "string", "format": "binary"}}


@router.get(
    "/{job_id}/frames/{n}.png",
    response_class=FileResponse,
    responses={200: {"content": {"image/png": BINARY}}, **problems(404, 409)},
)
def frame_png(job_id: JobId, n: FrameNo, services: Svc) -> Response:
    return _frame(services, job_id, n, "png")


@router.get(
    "/{job_id}/frames/{n}.exr",
    response_class=FileResponse,
    responses={200: {"content": {"image/x-exr": BINARY}}, **problems(404, 409)},
)
def frame_exr(job_id: JobId, n: FrameNo, services: Svc) -> Response:
    return _frame(services, job_id, n, "exr")


@router.get(
    "/{job_id}/texcoords.npz",
    response_class=FileResponse,
    responses={200: {"content": {"application/x-npz": BINARY}}, **problems(404, 409)},
)
def texcoords_npz(job_id: JobId, services: Svc) -> Response:
    return result_file(services, job_id, "texcoords.npz", "application/x-npz", "texcoords.npz")


@router.get(
    "/{job_id}/texcoords.json",
    response_class=FileResponse,
    responses={
        200: {"content": {"application/json": {"schema": {"type": "object"}}}},
        **problems(404, 409),
    },
)
def texcoords_json(job_id: JobId, services: Svc) -> Response:
    return result_file(services, job_id, "texcoords.json", "application/json")


@router.get(
    "/{job_id}/report.json",
    response_class=FileResponse,
    summary="The renderer's report: timings, work counters, GL renderer, per-layer QA",
    responses={
        200: {"content": {"application/json": {"schema": {"type": "object"}}}},
        **problems(404, 409),
    },
)
def report_json(job_id: JobId, services: Svc) -> Response:
    return result_file(services, job_id, "report.json", "application/json")
