"""The job table in SQLite: its columns and indexes, the columns added since the first table,
the fair-share pick over it, and a row read back as a ``JobRow``. The tenants' and webhooks'
tables are in ``tenants`` and ``webhooks``."""

from __future__ import annotations

import json
import sqlite3

from schemas.jobs import JobStatus
from service.backend.rows import JobRow

SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,                  -- 'job' or 'render' (POST /v1/render)
    idem_key TEXT UNIQUE,
    body_hash TEXT NOT NULL,
    scene TEXT NOT NULL,
    fault TEXT,
    status TEXT NOT NULL,
    attempts INTEGER NOT NULL DEFAULT 0,
    frames_done INTEGER NOT NULL DEFAULT 0,
    frames_total INTEGER NOT NULL,
    formats TEXT NOT NULL,
    texcoords TEXT NOT NULL,
    created_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    worker INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    report TEXT,
    error TEXT
);
CREATE INDEX IF NOT EXISTS jobs_queue ON jobs (status, created_at);
CREATE TABLE IF NOT EXISTS events (
    job_id TEXT NOT NULL,
    seq INTEGER NOT NULL,
    event TEXT NOT NULL,
    data TEXT NOT NULL,
    PRIMARY KEY (job_id, seq)
);
"""


INDEXES = """
CREATE INDEX IF NOT EXISTS jobs_result ON jobs (result_key, status);
CREATE INDEX IF NOT EXISTS jobs_files ON jobs (files);
CREATE INDEX IF NOT EXISTS jobs_tenant ON jobs (tenant, created_at);
CREATE INDEX IF NOT EXISTS jobs_fair ON jobs (status, tenant, created_at);
"""


ADDED_COLUMNS = {  # columns newer than the first job table, added to it when missing
    # sha256 of what decides the result's bytes (DESIGN §11)
    "result_key": "TEXT NOT NULL DEFAULT ''",
    # the result directory: this job's id, or that of the job whose files it shares
    "files": "TEXT",
    "cached_from": "TEXT",
    # DESIGN §18: the tenant that owns the job, and the labels it was given at submit
    "tenant": "TEXT NOT NULL DEFAULT 'local'",
    "labels": "TEXT NOT NULL DEFAULT '{}'",
}


FAIR_PICK = """
WITH heads AS (
    SELECT tenant, MIN(created_at) AS oldest FROM jobs WHERE status = 'queued' GROUP BY tenant
), running AS (
    SELECT tenant, COUNT(*) AS n FROM jobs WHERE status = 'running' GROUP BY tenant
)
SELECT heads.tenant FROM heads
LEFT JOIN running ON running.tenant = heads.tenant
LEFT JOIN quotas ON quotas.tenant = heads.tenant
LEFT JOIN turns ON turns.tenant = heads.tenant
WHERE COALESCE(quotas.running_jobs, ?1) IS NULL
   OR COALESCE(running.n, 0) < COALESCE(quotas.running_jobs, ?1)
ORDER BY COALESCE(running.n, 0), COALESCE(turns.last_start, 0), heads.oldest
LIMIT 1
"""


def row_of(r: sqlite3.Row) -> JobRow:
    return JobRow(
        id=r["id"],
        kind=r["kind"],
        idem_key=r["idem_key"],
        body_hash=r["body_hash"],
        scene=r["scene"],
        fault=r["fault"],
        status=JobStatus(r["status"]),
        attempts=r["attempts"],
        frames_done=r["frames_done"],
        frames_total=r["frames_total"],
        formats=json.loads(r["formats"]),
        texcoords=r["texcoords"],
        created_at=r["created_at"],
        started_at=r["started_at"],
        finished_at=r["finished_at"],
        worker=r["worker"],
        cancel_requested=bool(r["cancel_requested"]),
        report=json.loads(r["report"]) if r["report"] else None,
        error=json.loads(r["error"]) if r["error"] else None,
        result_key=r["result_key"],
        files=r["files"] or r["id"],
        cached_from=r["cached_from"],
        tenant=r["tenant"],
        labels=json.loads(r["labels"]),
    )
