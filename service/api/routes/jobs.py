"""/v1/jobs: submit, list, status, cancel, delete, events (the files: ``results``)."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Request, Response
from sse_starlette import EventSourceResponse, ServerSentEvent
from starlette.concurrency import run_in_threadpool

from schemas.jobs import Job, JobStatus
from schemas.tenants import JobPage
from service.api.auth import Reader, Writer
from service.api.deps import Svc
from service.api.http import CacheQuery, JobId, read_scene, use_cache
from service.api.openapi import problems, scene_body
from service.backend.rows import JOB_CURSOR
from service.core.errors import ProblemError
from service.jobs import lookup, outcome
from service.jobs.outcome import remove
from service.jobs.presenters import job_path, to_job
from service.jobs.submit import submit

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])
TERMINAL_EVENTS = ("succeeded", "failed", "cancelled")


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
        202: {
            "description": "queued — also a cache hit whose `expect` a worker compares"
            " (`cached_from` set, nothing rendered)",
            "headers": LOCATION,
            "links": JOB_LINKS,
        },
        **problems(413, 415, 422, 429, 503, 507),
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
        # a cache hit with expect is queued: its comparison runs on a worker (DESIGN §25)
        response.status_code = 201 if row.status == JobStatus.succeeded else 202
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
    return to_job(lookup.get(services, who.tenant, job_id))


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
    row = lookup.get(services, who.tenant, job_id)
    if row.status in (JobStatus.succeeded, JobStatus.failed):
        raise ProblemError(409, f"job {job_id} has already {row.status.value}")
    row = outcome.cancel(services, row)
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
    row = lookup.get(services, who.tenant, job_id)
    if not row.status.terminal:
        outcome.cancel(services, row)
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
    lookup.get(services, who.tenant, job_id)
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
