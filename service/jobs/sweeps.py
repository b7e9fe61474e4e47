"""Sweeps (DESIGN §16), written once for both back-ends: the cells of a sweep request become
jobs (``jobs.submit``), the sweep record lives beside the results (``sweeps/<id>.json`` in the
result store, a directory or fsspec URL both back-ends share), and expires with the jobs."""

from __future__ import annotations

import base64
import hashlib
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


def idempotent_id(tenant: str, idem_key: str) -> str:
    """The id of the sweep ``tenant``'s request with this Idempotency-Key makes: the same
    for every retry, so a retry finds the sweep (and its cells their jobs)."""
    digest = hashlib.sha256(f"{tenant}\n{idem_key}".encode()).digest()
    return base64.urlsafe_b64encode(digest[:12]).decode()


def request_hash(request: SweepRequest) -> str:
    return hashlib.sha256(request.model_dump_json(by_alias=True).encode()).hexdigest()


def replay(
    services: Services, tenant: str, request: SweepRequest, idem_key: str
) -> dict[str, Any] | None:
    """The sweep made before with ``idem_key`` (None: none was); a 422 when that key was
    used with a different request."""
    try:
        record = load(services.results, idempotent_id(tenant, idem_key), tenant)
    except ProblemError:
        return None
    if record.get("body_hash") != request_hash(request):
        raise ProblemError(422, "this Idempotency-Key was used with a different sweep", errors=[])
    return record


def create(
    services: Services,
    tenant: str,
    request: SweepRequest,
    *,
    use_cache: bool = True,
    idem_key: str | None = None,
) -> tuple[dict[str, Any], bool]:
    """Validate every cell, then submit one job per cell for ``tenant``: all or none (422
    naming the request's field, 429 when the queue or a quota has no room for all). With an
    ``idem_key`` used before for this request, the sweep it made (then False: not new)."""
    from service.jobs.scenes import check_scene

    if idem_key is not None and (old := replay(services, tenant, request, idem_key)):
        return old, False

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
        for k, (scene, cell) in enumerate(zip(scenes, combinations(request), strict=True)):
            # a retry racing the first request finds each cell's job by its own key
            cell_key = None if idem_key is None else f"sweep\n{idem_key}\n{k}"
            row, _ = submit.submit(services, tenant, scene, use_cache=use_cache, idem_key=cell_key)
            cells.append({"values": cell, "job": row.id})
    except ProblemError:  # the queue filled meanwhile, or the service is stopping: none
        for made in cells:
            outcome.remove(services.store, services.results, made["job"])
        raise
    now = time.time()
    sweep_id = secrets.token_urlsafe(12) if idem_key is None else idempotent_id(tenant, idem_key)
    record = {
        "id": sweep_id,
        "tenant": tenant,
        "body_hash": request_hash(request),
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
    return record, True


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
