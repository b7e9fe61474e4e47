"""One attempt at a job, the same for both back-ends: parse the scene, render it into a
scratch directory, publish the results; the outcome as the job store records it."""

from __future__ import annotations

import json
import logging
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from renderer.assets import AssetLookup
from schemas import Limits, Scene
from schemas.jobs import JobStatus
from service.backend.protocols import Store
from service.backend.rows import JobRow, cached_report
from service.files import location
from service.files.assets import AssetStore
from service.files.results import ResultStore
from service.files.space import full_message, out_of_space

log = logging.getLogger("texgen.attempt")


@dataclass(frozen=True)
class Outcome:
    status: JobStatus  # succeeded, cancelled or failed; queued: retry (the store failed)
    report: dict[str, Any] | None = None
    error: dict[str, Any] | None = None


@dataclass(frozen=True)
class CachedSource:
    """The succeeded job a cache hit with ``expect`` compares (DESIGN §25): its files are
    fetched instead of rendering."""

    id: str
    files: str
    attempt: str
    report: dict[str, Any]


def cached_source(store: Store, row: JobRow) -> CachedSource | None:
    """The source of a job queued as a cache hit to compare (``cached_from`` set while
    queued), if it is still there."""
    if not row.cached_from or row.status == JobStatus.succeeded:
        return None
    src = store.get(row.cached_from)
    if src is None or src.status != JobStatus.succeeded:
        return None
    return CachedSource(src.id, src.files, src.attempt, dict(src.report or {}))


def _fetch(results: ResultStore, source: CachedSource, tmp: Path) -> bool:
    """Copy the source's files (not its comparison's) into ``tmp``; False when they are gone
    (the source was deleted meanwhile: the job renders instead)."""
    tmp.mkdir(parents=True, exist_ok=True)
    names = [n for n in source.report.get("files", {}) if not n.startswith("diff_")]
    try:
        for name in names:
            with results.open(source.files, source.attempt, name) as src:
                (tmp / name).write_bytes(src.read())
    except FileNotFoundError:
        shutil.rmtree(tmp, ignore_errors=True)
        return False
    except Exception as exc:
        raise StoreError(location.describe(exc)) from exc
    return True


def _render_or_fetch(
    scene: Scene, tmp: Path, cached: CachedSource | None, results: ResultStore, **render: Any
) -> dict[str, Any]:
    """The render's report — or, for a cache hit to compare whose source is still there, the
    source's report with no work done (DESIGN §11: ``frames_rendered`` 0)."""
    from renderer.render import render_scene

    if cached is not None and _fetch(results, cached, tmp):
        report = cached_report(cached.report, len(scene.times()))
        report.pop("comparison", None)
        report["cached_from"] = cached.id
        return report
    return render_scene(scene, tmp, **render)


def _compare(scene: Scene, tmp: Path, report: dict[str, Any], lookup: AssetLookup) -> None:
    """Run ``expect``'s comparison into the report (and report.json), timed as ``compare``."""
    if scene.expect is None:
        return
    from service.jobs.expect import compare_outputs

    t0 = time.perf_counter()
    report["comparison"] = compare_outputs(scene, tmp, lookup)
    timings = report.setdefault("timings_ms", {})
    timings["compare"] = round((time.perf_counter() - t0) * 1e3, 3)
    path = tmp / "report.json"
    if path.is_file():
        data = json.loads(path.read_text())
        data["comparison"] = report["comparison"]
        path.write_text(json.dumps(data, indent=2))


class StoreError(Exception):
    """The result or asset store failed under an attempt: not the job's fault — retried."""


def _lookup(assets: AssetStore, asset_id: str) -> Any:
    """An asset's bytes; the store failing is a ``StoreError`` (retried), unlike an id that
    is not there (``KeyError``: the scene's fault)."""
    try:
        return assets.lookup(asset_id)
    except KeyError:
        raise
    except Exception as exc:
        raise StoreError(location.describe(exc)) from exc


def _storage(job_id: str, tmp: Path, exc: BaseException) -> Outcome:
    """A full disk under an attempt (DESIGN §28): retried like a store that failed (the pool
    starts no job until there is room again), ``failed`` with kind ``storage`` once the
    attempts are spent."""
    log.warning("disk full under an attempt: %s", exc, extra={"job_id": job_id})
    where = tmp.parent if tmp.parent.exists() else tmp
    return Outcome(JobStatus.queued, error={"kind": "storage", "message": full_message(where, exc)})


def _store_failed(job_id: str, tmp: Path, exc: StoreError, slack: int) -> Outcome:
    if out_of_space(exc, tmp, slack):  # a local result store on a full disk
        return _storage(job_id, tmp, exc.__cause__ or exc)
    log.warning("store failed under an attempt: %s", exc, extra={"job_id": job_id})
    return Outcome(JobStatus.queued, error={"kind": "store", "message": str(exc)})


def _publish(results: ResultStore, tmp: Path, job_id: str, report: dict[str, Any]) -> Outcome:
    """Publish the attempt's files; the succeeded outcome with what they are."""
    try:
        attempt, manifest = results.publish(tmp, job_id)
    except Exception as exc:
        raise StoreError(location.describe(exc)) from exc
    report["attempt"] = attempt  # downloads read this attempt's prefix (DESIGN §20)
    report["files"] = {name: m["sha256"] for name, m in manifest.items()}
    # what the job stores: the stored-bytes quota counts it (DESIGN §18)
    report["bytes"] = sum(int(m["size"]) for m in manifest.values())
    return Outcome(JobStatus.succeeded, report=report)


def run_attempt(
    job_id: str,
    scene_json: str,
    tmp: Path,
    *,
    limits: Limits,
    png_compression: int,
    results: ResultStore,
    assets: AssetStore,
    progress: Callable[[int, int], None],
    cancelled: Callable[[], bool],
    encode_threads: int,
    reraise: tuple[type[BaseException], ...] = (),
    cached: CachedSource | None = None,
    disk_slack: int = 0,
) -> Outcome:
    """Render ``scene_json`` (validated against ``limits``) into ``tmp`` and publish
    it. Bad input and render errors become a ``failed`` outcome (the worker lives on);
    exceptions in ``reraise`` (Celery's soft time limit) propagate; a full disk (within
    ``disk_slack`` bytes) is a retry of kind ``storage``. ``tmp`` is gone after.
    With ``expect`` the frames are compared after; a ``cached`` source is compared instead
    of rendering (DESIGN §25)."""
    from renderer.render import RenderCancelledError
    from schemas import SceneError, parse_scene_json

    shutil.rmtree(tmp, ignore_errors=True)
    try:
        scene = parse_scene_json(scene_json, limits)

        def lookup(asset_id: str) -> Any:
            return _lookup(assets, asset_id)

        report = _render_or_fetch(
            scene, tmp, cached, results, limits=limits, progress=progress,
            cancelled=cancelled, png_compression=png_compression,
            encode_threads=encode_threads, assets=lookup,
        )  # fmt: skip
        _compare(scene, tmp, report, lookup)
        return _publish(results, tmp, job_id, report)
    except reraise:
        raise
    except StoreError as exc:
        return _store_failed(job_id, tmp, exc, disk_slack)
    except RenderCancelledError:
        return Outcome(JobStatus.cancelled)
    except SceneError as exc:
        errors = [e.as_dict() for e in exc.errors]
        error = {"kind": "invalid", "message": str(exc), "errors": errors}
        return Outcome(JobStatus.failed, error=error)
    except Exception as exc:  # an error while rendering: reported, the worker lives on
        if out_of_space(exc, tmp, disk_slack):  # the scratch disk filled: not the scene's
            return _storage(job_id, tmp, exc)
        log.exception("render failed", extra={"job_id": job_id})
        return Outcome(
            JobStatus.failed, error={"kind": "render", "message": f"{type(exc).__name__}: {exc}"}
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
