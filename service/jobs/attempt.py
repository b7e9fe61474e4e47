"""One attempt at a job, the same for both back-ends: parse the scene, render it into a
scratch directory, publish the results; the outcome as the job store records it."""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from schemas import Limits
from schemas.jobs import JobStatus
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


def _published(
    report: dict[str, Any], attempt: str, manifest: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    report["attempt"] = attempt  # downloads read this attempt's prefix (DESIGN §20)
    report["files"] = {name: m["sha256"] for name, m in manifest.items()}
    # what the job stores: the stored-bytes quota counts it (DESIGN §18)
    report["bytes"] = sum(int(m["size"]) for m in manifest.values())
    return report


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
    disk_slack: int = 0,
) -> Outcome:
    """Render ``scene_json`` (validated against ``limits``) into ``tmp`` and publish
    it. Bad input and render errors become a ``failed`` outcome (the worker lives on);
    exceptions in ``reraise`` (Celery's soft time limit) propagate; a full disk (within
    ``disk_slack`` bytes) is a retry of kind ``storage``. ``tmp`` is gone after."""
    from renderer.render import RenderCancelledError, render_scene
    from schemas import SceneError, parse_scene_json

    shutil.rmtree(tmp, ignore_errors=True)
    try:
        scene = parse_scene_json(scene_json, limits)
        report = render_scene(
            scene,
            tmp,
            limits=limits,
            progress=progress,
            cancelled=cancelled,
            png_compression=png_compression,
            encode_threads=encode_threads,
            assets=lambda asset_id: _lookup(assets, asset_id),
        )
        try:
            attempt, manifest = results.publish(tmp, job_id)
        except Exception as exc:
            raise StoreError(location.describe(exc)) from exc
        return Outcome(JobStatus.succeeded, report=_published(report, attempt, manifest))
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
