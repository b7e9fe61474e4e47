"""Sweeps (DESIGN §16), written once for both back-ends: the cells of a sweep request become
jobs (``jobs.submit``), the sweep record lives beside the results (``sweeps/<id>.json`` in the
result store, a directory or fsspec URL both back-ends share), and expires with the jobs."""

from __future__ import annotations

import json
import secrets
import time
from typing import Any

from renderer.pipeline import frame_name
from schemas import SceneError
from schemas.jobs import JobStatus, Sweep, SweepCell, SweepLinks, SweepValue
from schemas.sweeps import SweepRequest, cell_scenes, combinations, label
from service.core.errors import ProblemError, invalid
from service.files.results import SWEEPS, ResultStore
from service.jobs import outcome, submit
from service.jobs.context import Services
from service.jobs.presenters import iso, to_job

FOLDER = SWEEPS


def sweep_path(sweep_id: str) -> str:
    return f"/v1/sweeps/{sweep_id}"


def create(
    services: Services, tenant: str, request: SweepRequest, *, use_cache: bool = True
) -> dict[str, Any]:
    """Validate every cell, then submit one job per cell for ``tenant``: all or none (422
    naming the request's field, 429 when the queue or a quota has no room for all)."""
    from service.jobs.scenes import check_scene

    try:
        scenes = cell_scenes(request, services.settings.limits)
    except SceneError as exc:
        raise invalid(exc) from None
    for scene, cell in zip(scenes, combinations(request), strict=True):
        check_scene(scene, services, tenant, prefix="/scene", cell=label(cell))
    room = services.settings.queue_capacity - services.store.queued()
    if len(scenes) > room:
        raise ProblemError(
            429,
            f"the sweep has {len(scenes)} cells and the queue room for {max(room, 0)}",
            headers={"Retry-After": submit.retry_after(services)},
        )
    cells: list[dict[str, Any]] = []
    try:
        for scene, cell in zip(scenes, combinations(request), strict=True):
            row, _ = submit.submit(services, tenant, scene, use_cache=use_cache)
            cells.append({"values": cell, "job": row.id})
    except ProblemError:  # the queue filled meanwhile, or the service is stopping: none
        for made in cells:
            outcome.remove(services.store, services.results, made["job"])
        raise
    sweep_id, now = secrets.token_urlsafe(12), time.time()
    record = {
        "id": sweep_id,
        "tenant": tenant,
        "created_at": now,
        "columns": len(request.vary[-1].values),
        "cells": cells,
    }
    try:
        save(services.results, record)
        if any("sweep.completed" in e["events"] for e in services.store.endpoints_of(tenant)):
            services.store.open_sweep(sweep_id, tenant, now)  # its sweep.completed to come
    except Exception:  # the store failed: no sweep, so no cells either (the client retries)
        for made in cells:
            outcome.remove(services.store, services.results, made["job"])
        raise
    return record


def save(results: ResultStore, record: dict[str, Any]) -> None:
    fs, path = results.fs, f"{results.root}/{FOLDER}"
    fs.makedirs(path, exist_ok=True)
    with fs.open(f"{path}/{record['id']}.json", "w") as f:
        json.dump(record, f)


def load(results: ResultStore, sweep_id: str, tenant: str | None = None) -> dict[str, Any]:
    """The sweep record (``tenant``'s, when given), or a 404 problem — the same for another
    tenant's sweep as for none."""
    path = f"{results.root}/{FOLDER}/{sweep_id}.json"
    if not results.fs.exists(path):
        raise ProblemError(404, f"no sweep {sweep_id}")
    with results.fs.open(path, "r") as f:
        record: dict[str, Any] = json.load(f)
    if tenant is not None and record.get("tenant", "local") != tenant:
        raise ProblemError(404, f"no sweep {sweep_id}")
    return record


def expire(results: ResultStore, before: float) -> list[str]:
    """Remove the sweep records made before ``before`` (their jobs expire on their own)."""
    path = f"{results.root}/{FOLDER}"
    if not results.fs.exists(path):
        return []
    gone = []
    for name in results.fs.ls(path, detail=False):
        sweep_id = str(name).rsplit("/", 1)[-1].removesuffix(".json")
        try:
            created = float(load(results, sweep_id)["created_at"])
        except (ProblemError, ValueError, KeyError, json.JSONDecodeError):
            continue
        if created < before:
            results.fs.rm(f"{path}/{sweep_id}.json")
            gone.append(sweep_id)
    return gone


def resource(services: Services, record: dict[str, Any]) -> Sweep:
    cells, statuses = [], []
    for k, cell in enumerate(record["cells"]):
        row = services.store.get(cell["job"])
        statuses.append(row.status if row is not None else None)
        values = [SweepValue(pointer=p, value=v) for p, v in cell["values"]]
        job = to_job(row) if row is not None else None
        cells.append(SweepCell(index=k, values=values, label=label(cell["values"]), job=job))
    status = aggregate(statuses)
    base = sweep_path(record["id"])
    return Sweep(
        id=record["id"],
        status=status,
        created_at=iso(record["created_at"]) or "",
        columns=record["columns"],
        cells=cells,
        links=SweepLinks(self_=base, sheet=f"{base}/sheet.png" if status == "succeeded" else None),
    )


def aggregate(statuses: list[JobStatus | None]) -> Any:
    if any(s is None for s in statuses):
        return "expired"
    if all(s == JobStatus.succeeded for s in statuses):
        return "succeeded"
    if all(s is not None and s.terminal for s in statuses):
        return "failed"
    if any(s == JobStatus.running for s in statuses) or any(
        s is not None and s.terminal for s in statuses
    ):
        return "running"
    return "queued"


def sheet_png(services: Services, record: dict[str, Any]) -> bytes:
    """The contact sheet: 409 until every cell has succeeded."""
    import io

    from renderer.sheet import contact_sheet

    rows = [services.store.get(cell["job"]) for cell in record["cells"]]
    status = aggregate([row.status if row is not None else None for row in rows])
    if status != "succeeded":
        raise ProblemError(409, f"sweep {record['id']} is {status}: the sheet needs every cell")
    frames = [
        io.BytesIO(services.results.open(row.files, row.attempt, frame_name(0, "png")).read())
        for row in rows
        if row is not None
    ]
    labels = [label(cell["values"]) for cell in record["cells"]]
    out = io.BytesIO()
    contact_sheet(frames, labels, record["columns"]).save(out, format="PNG")
    return out.getvalue()
