"""Rows as API resources: a job (also the data of its webhook events and of a sweep's cells,
hence here, below the routes), a key (``POST /v1/keys`` and ``texgen keys``)."""

from __future__ import annotations

import datetime as dt
import re

from renderer.pipeline import MASK
from schemas.expect import Comparison
from schemas.jobs import Job, JobError, JobLinks, JobStatus, Progress
from schemas.output import ANIMATIONS, FRAME_FORMATS, GLB, USDZ
from schemas.tenants import KeyCreated, KeyInfo
from service.backend.rows import JobRow, KeyRow


def iso(ts: float | None) -> str | None:
    if ts is None:
        return None
    return dt.datetime.fromtimestamp(ts, dt.UTC).isoformat(timespec="milliseconds")


def job_path(job_id: str) -> str:
    return f"/v1/jobs/{job_id}"


def frame_links(row: JobRow) -> list[str]:
    base = job_path(row.id)
    formats = [f for f in row.formats if f in FRAME_FORMATS]
    return [f"{base}/frames/{n}.{fmt}" for n in range(row.frames_total) for fmt in formats]


def animation_links(row: JobRow) -> list[str]:
    return [f"{job_path(row.id)}/frames.{fmt}" for fmt in row.formats if fmt in ANIMATIONS]


def has_mask(row: JobRow) -> bool:
    """Whether the job's files hold mask.png (the scene asked for ``report.mask``)."""
    return MASK in row.digests


BAKE_FILE = re.compile(r"bake_layer\d+\.(png|exr)")
DIFF_FILE = re.compile(r"diff_\d{4,}\.png")


def bake_links(row: JobRow) -> list[str]:
    """The bake files the job wrote (``output.bake``), as links."""
    base = job_path(row.id)
    return [f"{base}/{name}" for name in sorted(row.digests) if BAKE_FILE.fullmatch(name)]


def diff_links(row: JobRow) -> list[str]:
    """The comparison's diff images (``expect``, DESIGN §25), as links."""
    base = job_path(row.id)
    return [f"{base}/{name}" for name in sorted(row.digests) if DIFF_FILE.fullmatch(name)]


def comparison(row: JobRow) -> Comparison | None:
    """The report's comparison, each frame's ``diff`` file as its URL."""
    data = (row.report or {}).get("comparison")
    if not data or row.status != JobStatus.succeeded:
        return None
    base = job_path(row.id)
    frames = [
        dict(f, diff=f"{base}/{f['diff']}" if f.get("diff") else None) for f in data["frames"]
    ]
    return Comparison.model_validate(dict(data, frames=frames))


def to_job(row: JobRow) -> Job:
    base = job_path(row.id)
    report = row.report or {}
    timings = dict(report.get("timings_ms", {}))
    if row.started_at is not None:
        timings["queued"] = round((row.started_at - row.created_at) * 1e3, 3)
    done = row.status == JobStatus.succeeded
    links = JobLinks(
        self_=base,
        events=f"{base}/events",
        frames=frame_links(row) if done else [],
        animations=animation_links(row) if done else [],
        texcoords=f"{base}/texcoords.{row.texcoords}" if done and row.texcoords != "none" else None,
        report=f"{base}/report.json" if done else None,
        mask=f"{base}/mask.png" if done and has_mask(row) else None,
        scene=f"{base}/scene.glb" if done and GLB in row.formats else None,
        usd=f"{base}/scene.usdz" if done and USDZ in row.formats else None,
        bakes=bake_links(row) if done else [],
        diffs=diff_links(row) if done else [],
    )
    return Job(
        id=row.id,
        status=row.status,
        progress=Progress(frames_done=row.frames_done, frames_total=row.frames_total),
        attempts=row.attempts,
        created_at=iso(row.created_at) or "",
        started_at=iso(row.started_at),
        finished_at=iso(row.finished_at),
        timings=timings,
        work=dict(report.get("work", {})),
        qa=list(report.get("layers", [])),
        accuracy=report.get("accuracy"),
        comparison=comparison(row),
        error=JobError.model_validate(row.error) if row.error else None,
        cached_from=row.cached_from or report.get("cached_from"),
        links=links,
    )


def key_info(row: KeyRow) -> KeyInfo:
    return KeyInfo.model_validate(
        {
            "id": row.id,
            "tenant": row.tenant,
            "scopes": list(row.scopes),
            "created_at": iso(row.created_at) or "",
            "expires_at": iso(row.expires_at),
            "revoked_at": iso(row.revoked_at),
        }
    )


def key_created(row: KeyRow, key: str) -> KeyCreated:
    """What ``POST /v1/keys`` and ``texgen keys create`` print: the key, this once."""
    return KeyCreated.model_validate(
        {
            "id": row.id,
            "key": key,
            "tenant": row.tenant,
            "scopes": list(row.scopes),
            "expires_at": iso(row.expires_at),
        }
    )
