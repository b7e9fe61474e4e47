"""Shared route helpers: reading a scene from a request, OpenAPI fragments."""

from __future__ import annotations

import hashlib
import json
import math
from importlib import resources
from typing import Any

from fastapi import Request
from starlette.concurrency import run_in_threadpool

from schemas import Scene, SceneError, parse_scene
from schemas.jobs import ProblemDetail
from service.deps import Services
from service.problems import ProblemError, invalid

JSON_TYPES = ("application/json", "application/scene+json")


def check_json(request: Request) -> None:
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if ctype not in JSON_TYPES:
        raise ProblemError(415, f"the body must be application/json, not {ctype or 'unspecified'}")


def _parse(body: bytes, services: Services) -> Scene:
    try:
        data = json.loads(body)
    except (ValueError, UnicodeDecodeError) as exc:
        raise invalid(SceneError.at("", f"not valid JSON: {exc}")) from None
    try:
        scene = parse_scene(data, services.settings.limits)
    except SceneError as exc:
        raise invalid(exc) from None
    missing = [
        ProblemDetail(pointer=ptr, message=f"no asset {asset_id}: upload it to /v1/assets first")
        for ptr, asset_id in scene.asset_refs()
        if services.assets.info(asset_id) is None
    ]
    if missing:
        raise ProblemError(422, "the scene names assets that do not exist", errors=missing)
    return scene


async def read_scene(request: Request, services: Services) -> Scene:
    """The request's scene, validated against this service's limits, assets checked."""
    check_json(request)
    body = await request.body()
    return await run_in_threadpool(_parse, body, services)


def scene_hash(scene: Scene) -> str:
    return hashlib.sha256(scene.model_dump_json().encode()).hexdigest()


def retry_after(services: Services) -> str:
    queued = services.store.queued()
    per_job = services.store.mean_run_s()
    return str(max(1, math.ceil(queued * per_job / services.settings.workers)))


def examples() -> dict[str, Any]:
    out = {}
    for name in ("matrix", "projector", "sphere_map", "combined"):
        text = resources.files("renderer").joinpath(f"examples/{name}.json").read_text()
        out[name] = {"summary": f"the {name} example", "value": json.loads(text)}
    return out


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
        404: "no such job, frame or asset",
        406: "the Accept header asks for a type this route cannot give",
        409: "the job has not succeeded (or has finished and cannot be cancelled)",
        413: "the body is over the size limit",
        415: "the body's content type is not accepted",
        422: "invalid input: `errors` names each field by JSON pointer",
        429: "the queue is full: retry after `Retry-After` seconds",
        502: "the job's worker crashed on every attempt",
        503: "no worker is ready, or the service is draining",
        504: "the job did not finish in time; it goes on (see `job_id`)",
    }
    out: dict[int | str, dict[str, Any]] = {}
    for c in codes:
        entry: dict[str, Any] = {"description": text[c]}
        if c == 429:
            entry["headers"] = {
                "Retry-After": {"schema": {"type": "integer"}, "description": "seconds"}
            }
        out[c] = entry
    return out
