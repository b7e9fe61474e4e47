"""/v1/sweeps: a scene and values to vary; one job per combination and a contact sheet."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Request, Response
from fastapi import Path as PathParam
from starlette.concurrency import run_in_threadpool

from renderer import example_scenes
from schemas import SceneError
from schemas.jobs import Sweep
from schemas.sweeps import parse_sweep_json
from service.api.auth import Reader, Writer
from service.api.deps import Svc
from service.api.http import CacheQuery, IdempotencyKey, check_json, use_cache
from service.api.openapi import binary, problems
from service.core.errors import invalid
from service.jobs import sweeps

router = APIRouter(prefix="/v1/sweeps", tags=["sweeps"])
SweepId = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_-]{1,64}$", description="a sweep's id")]
LINKS = {
    "GetSweep": {"operationId": "get_sweep", "parameters": {"sweep_id": "$response.body#/id"}},
    "SweepSheet": {"operationId": "sweep_sheet", "parameters": {"sweep_id": "$response.body#/id"}},
}


def body_schema() -> dict[str, Any]:
    return {
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {
                    "schema": {"$ref": "#/components/schemas/SweepRequest"},
                    "example": {
                        "scene": json.loads(example_scenes.text(example_scenes.names()[0])),
                        "vary": [
                            {"pointer": "/base_color", "values": [[1, 1, 1, 1], [1, 0.6, 0.3, 1]]},
                            {"pointer": "/quality", "values": ["draft", "exact"]},
                        ],
                    },
                }
            },
        }
    }


@router.post(
    "",
    status_code=201,
    response_model=Sweep,
    operation_id="create_sweep",
    summary="Render a scene once per combination of values at JSON pointers (≤ 64 cells)",
    openapi_extra=body_schema(),
    responses={
        200: {
            "model": Sweep,
            "description": "the sweep made earlier with this Idempotency-Key",
            "headers": {"Location": {"schema": {"type": "string"}}},
            "links": LINKS,
        },
        201: {"headers": {"Location": {"schema": {"type": "string"}}}, "links": LINKS},
        **problems(413, 415, 422, 429, 503, 507),
    },
)
async def create_sweep(
    request: Request,
    response: Response,
    services: Svc,
    who: Writer,
    cache: CacheQuery = True,
    idempotency_key: IdempotencyKey = None,
) -> Sweep:
    check_json(request)
    body = await request.body()
    try:
        sweep = parse_sweep_json(body)
    except SceneError as exc:
        raise invalid(exc) from None
    record, created = await run_in_threadpool(
        sweeps.create,
        services,
        who.tenant,
        sweep,
        use_cache=use_cache(cache, request),
        idem_key=idempotency_key,
    )
    if not created:
        response.status_code = 200
    response.headers["Location"] = sweeps.sweep_path(record["id"])
    return sweeps.resource(services, record)


@router.get("/{sweep_id}", response_model=Sweep, operation_id="get_sweep", responses=problems(404))
def get_sweep(sweep_id: SweepId, services: Svc, who: Reader) -> Sweep:
    return sweeps.resource(services, sweeps.load(services.results, sweep_id, who.tenant))


@router.get(
    "/{sweep_id}/sheet.png",
    response_class=Response,
    operation_id="sweep_sheet",
    summary="The contact sheet: each cell's frame 0, labelled with its values",
    responses={200: {"content": binary("image/png")}, **problems(404, 409)},
)
async def sweep_sheet(sweep_id: SweepId, services: Svc, who: Reader) -> Response:
    record = sweeps.load(services.results, sweep_id, who.tenant)
    png = await run_in_threadpool(sweeps.sheet_png, services, record)
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})
