"""The job table (SQLite) and each job's event log, under the data directory.

State changes and the events that announce them are written in one transaction, so the event
stream (``/events``) and the job resource never disagree, and both survive a restart.
"""

from __future__ import annotations

import json
import secrets
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

from schemas.jobs import JobStatus
from service.backend.embedded.notify import Notifier
from service.backend.embedded.schema import ADDED_COLUMNS, FAIR_PICK, INDEXES, SCHEMA, row_of
from service.backend.embedded.tenants import TenantTables
from service.backend.embedded.transactions import Transactions
from service.backend.embedded.webhooks import WebhookTables
from service.backend.protocols import retry_or_fail
from service.backend.rows import (
    ACTIVE,
    Event,
    IdempotencyConflictError,
    JobRow,
    TenantUsage,
    cached_report,
    job_page,
    parse_job_cursor,
)
from service.files.space import DiskRoom
from service.jobs.presenters import job_path
from service.webhooks import deliveries


class JobStore(Transactions, TenantTables, WebhookTables):
    def __init__(
        self, path: Path, notifier: Notifier | None = None, room: DiskRoom | None = None
    ) -> None:
        self.notifier = notifier or Notifier()
        self.room = room  # the reserve that keeps it writable on a full disk (DESIGN §28)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
        self.db.row_factory = sqlite3.Row
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.executescript(SCHEMA)
        have = {r["name"] for r in self.db.execute("PRAGMA table_info(jobs)")}
        for name, decl in ADDED_COLUMNS.items():
            if name not in have:
                self.db.execute(f"ALTER TABLE jobs ADD COLUMN {name} {decl}")
        self.db.executescript(INDEXES)
        self._tenant_schema()
        self._webhook_schema()
        self.lock = threading.RLock()
        self.depth = 0

    def now(self) -> float:
        """Unix seconds by SQLite's clock: the rolling windows' (DESIGN §28)."""
        with self.lock:
            row = self.db.execute("SELECT (julianday('now') - 2440587.5) * 86400.0").fetchone()
        return float(row[0])

    def close(self) -> None:
        with self.lock:
            self.db.close()

    # ------------------------------------------------------------------ events

    def _event(self, db: sqlite3.Connection, job_id: str, event: str, **data: Any) -> None:
        row = db.execute(
            "SELECT COALESCE(MAX(seq), 0) FROM events WHERE job_id = ?", (job_id,)
        ).fetchone()
        db.execute(
            "INSERT INTO events (job_id, seq, event, data) VALUES (?, ?, ?, ?)",
            (job_id, row[0] + 1, event, json.dumps(data)),
        )
        self.pending.append(job_id)
        if event in deliveries.JOB_EVENTS:
            self._hook(db, job_id, event)

    def _hook(self, db: sqlite3.Connection, job_id: str, event: str) -> None:
        """The deliveries a job's event makes for its tenant's endpoints (DESIGN §19), in
        the transaction of the state change: the body is the job as it is now."""
        r = db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        endpoints = self._tenant_endpoints(db, r["tenant"])
        if not endpoints:
            return
        now = time.time()
        progress_at = self._progress_at(db, job_id) if event == "progress" else None
        kind = deliveries.job_event(event, progress_at, now)
        if kind is None:
            return
        text = deliveries.body(kind, deliveries.job_data(row_of(r)), now)
        made = deliveries.fan_out(endpoints, kind, job_path(job_id), text, now)
        self._insert_deliveries(db, made)
        if made and kind == "job.progress":
            self._progress_sent(db, job_id, now)

    def events_after(self, job_id: str, seq: int) -> list[Event]:
        with self.lock:
            rows = self.db.execute(
                "SELECT seq, event, data FROM events WHERE job_id = ? AND seq > ? ORDER BY seq",
                (job_id, seq),
            ).fetchall()
        return [Event(r["seq"], r["event"], json.loads(r["data"])) for r in rows]

    # ------------------------------------------------------------------ jobs

    def create(
        self,
        *,
        kind: str,
        scene: str,
        body_hash: str,
        frames_total: int,
        formats: list[str],
        texcoords: str,
        result_key: str = "",
        use_cache: bool = False,
        idem_key: str | None = None,
        fault: str | None = None,
        tenant: str = "local",
        labels: dict[str, str] | None = None,
        cached_from: str | None = None,
        max_queued: int | None = None,
    ) -> tuple[JobRow, bool]:
        """Insert a queued job of ``tenant`` (with ``max_queued``: only while it has fewer
        queued jobs, in the same transaction); with an ``idem_key`` seen before, return that
        job instead (``created`` is then False). Raises ``IdempotencyConflictError`` for a
        different body. With ``use_cache``, a succeeded job of the same ``result_key`` makes
        the new job succeeded at once, sharing that job's files (``cached_from``). A queued job
        may name its ``cached_from`` itself: a cache hit whose comparison a worker runs (§25)."""
        with self.tx() as db:
            if idem_key is not None:
                old = db.execute("SELECT * FROM jobs WHERE idem_key = ?", (idem_key,)).fetchone()
                if old is not None:
                    if old["body_hash"] != body_hash:
                        raise IdempotencyConflictError(idem_key)
                    return row_of(old), False
            source = self._cache_source(db, result_key) if use_cache and result_key else None
            if source is None and max_queued is not None:
                self._within_queued_quota(db, tenant, max_queued)
            job_id = secrets.token_urlsafe(12)
            now = time.time()
            db.execute(
                "INSERT INTO jobs (id, kind, idem_key, body_hash, scene, fault, status,"
                " frames_total, formats, texcoords, created_at, result_key, files, tenant,"
                " labels, cached_from)"
                " VALUES (?, ?, ?, ?, ?, ?, 'queued', ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (job_id, kind, idem_key, body_hash, scene, fault, frames_total,
                 json.dumps(formats), texcoords, now, result_key, job_id, tenant,
                 json.dumps(labels or {}), cached_from),
            )  # fmt: skip
            self._event(db, job_id, "queued", status="queued", frames_total=frames_total)
            if source is not None:
                self._succeed_from(db, job_id, source, frames_total, now)
            row = db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return row_of(row), True

    def insert_job_within_quota(self, max_queued: int | None, **fields: Any) -> tuple[JobRow, bool]:
        return self.create(**fields, max_queued=max_queued)

    @staticmethod
    def _cache_source(db: sqlite3.Connection, result_key: str) -> JobRow | None:
        """The latest succeeded job with this result key, if any."""
        found = db.execute(
            "SELECT * FROM jobs WHERE result_key = ? AND status = 'succeeded'"
            " ORDER BY finished_at DESC LIMIT 1",
            (result_key,),
        ).fetchone()
        return row_of(found) if found else None

    def _succeed_from(
        self, db: sqlite3.Connection, job_id: str, source: JobRow, frames_total: int, now: float
    ) -> None:
        """A new job answered from ``source``'s files: succeeded at once, sharing them."""
        db.execute(
            "UPDATE jobs SET status = 'succeeded', started_at = ?, finished_at = ?,"
            " frames_done = frames_total, files = ?, cached_from = ?, report = ?"
            " WHERE id = ?",
            (now, now, source.files, source.id,
             json.dumps(cached_report(source.report, frames_total)), job_id),
        )  # fmt: skip
        self._event(db, job_id, "succeeded", status="succeeded", cached_from=source.id)

    def has_result(self, result_key: str) -> bool:
        """Whether a succeeded job has this result key (a submit would be a cache hit)."""
        return self.cache_source(result_key) is not None

    def cache_source(self, result_key: str) -> JobRow | None:
        """The latest succeeded job with this result key, if any."""
        with self.lock:
            return self._cache_source(self.db, result_key)

    def get(self, job_id: str) -> JobRow | None:
        with self.lock:
            row = self.db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return row_of(row) if row else None

    def claim_next(self, worker: int, running_cap: int | None = None) -> JobRow | None:
        """Fair share (DESIGN §18): the oldest queued job of the tenant with the fewest
        running jobs — ties: the tenant that has waited longest, i.e. whose last job started
        longest ago (never: first), then the oldest queued job — skipping tenants at their
        running-jobs quota (``running_cap`` where no override says otherwise); now running on
        ``worker`` with one more attempt."""
        with self.tx() as db:
            pick = db.execute(FAIR_PICK, (running_cap,)).fetchone()
            if pick is None:
                return None
            row = db.execute(
                "SELECT id FROM jobs WHERE status = 'queued' AND tenant = ?"
                " ORDER BY created_at LIMIT 1",
                (pick[0],),
            ).fetchone()
            now = time.time()
            db.execute(
                "UPDATE jobs SET status = 'running', attempts = attempts + 1, worker = ?,"
                " started_at = COALESCE(started_at, ?), frames_done = 0 WHERE id = ?",
                (worker, now, row["id"]),
            )
            db.execute("INSERT OR REPLACE INTO turns VALUES (?, ?)", (pick[0], now))
            job = row_of(db.execute("SELECT * FROM jobs WHERE id = ?", (row["id"],)).fetchone())
            self._event(db, job.id, "running", status="running", attempt=job.attempts)
        return job

    def progress(self, job_id: str, done: int, total: int) -> None:
        with self.tx() as db:
            cur = db.execute(
                "UPDATE jobs SET frames_done = ? WHERE id = ? AND status = 'running'",
                (done, job_id),
            )
            if cur.rowcount:
                self._event(db, job_id, "progress", frames_done=done, frames_total=total)

    def finish(
        self,
        job_id: str,
        status: JobStatus,
        *,
        report: dict[str, Any] | None = None,
        error: dict[str, Any] | None = None,
    ) -> bool:
        """Move an active job to a terminal state; False if it was already terminal."""
        assert status.terminal
        with self.tx() as db:
            cur = db.execute(
                "UPDATE jobs SET status = ?, finished_at = ?, worker = NULL, report = ?,"
                " error = ?, frames_done = CASE WHEN ? = 'succeeded' THEN frames_total"
                " ELSE frames_done END WHERE id = ? AND status IN (?, ?)",
                (
                    status.value,
                    time.time(),
                    json.dumps(report) if report is not None else None,
                    json.dumps(error) if error is not None else None,
                    status.value,
                    job_id,
                    *ACTIVE,
                ),
            )
            if not cur.rowcount:
                return False
            data: dict[str, Any] = {"status": status.value}
            if error is not None:
                data["error"] = error
            self._event(db, job_id, status.value, **data)
        return True

    def requeue(self, job_id: str, reason: str, *, refund: bool = False) -> bool:
        """Put a running job back in the queue (its worker died, or the service is draining).
        ``refund`` takes back the attempt (the job was not at fault)."""
        with self.tx() as db:
            cur = db.execute(
                "UPDATE jobs SET status = 'queued', worker = NULL, frames_done = 0,"
                " attempts = attempts - ? WHERE id = ? AND status = 'running'",
                (1 if refund else 0, job_id),
            )
            if not cur.rowcount:
                return False
            self._event(db, job_id, "queued", status="queued", reason=reason)
        return True

    def request_cancel(self, job_id: str) -> JobRow | None:
        """Cancel a queued job now; flag a running one (its worker stops between frames)."""
        with self.tx() as db:
            row = db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                return None
            if row["status"] == "queued":
                db.execute(
                    "UPDATE jobs SET status = 'cancelled', finished_at = ? WHERE id = ?",
                    (time.time(), job_id),
                )
                self._event(db, job_id, "cancelled", status="cancelled")
            elif row["status"] == "running":
                db.execute("UPDATE jobs SET cancel_requested = 1 WHERE id = ?", (job_id,))
            row = db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return row_of(row)

    def recover(self, max_attempts: int) -> list[str]:
        """At start-up: jobs left running by a previous process go back to the queue (or fail,
        with their attempts used up). Returns their ids."""
        with self.lock:
            rows = self.db.execute("SELECT id, attempts FROM jobs WHERE status = 'running'")
            running = [(r["id"], r["attempts"]) for r in rows.fetchall()]
        for job_id, attempts in running:
            retry_or_fail(
                self, job_id, attempts, max_attempts, kind="crashed",
                reason="the service restarted while the job was running",
                failed="the service stopped during the job",
            )  # fmt: skip
        return [j for j, _ in running]

    def counts(self) -> dict[str, int]:
        with self.lock:
            rows = self.db.execute("SELECT status, COUNT(*) FROM jobs GROUP BY status").fetchall()
        out = {s.value: 0 for s in JobStatus}
        out.update({r[0]: r[1] for r in rows})
        return out

    def queued(self) -> int:
        with self.lock:
            return int(
                self.db.execute("SELECT COUNT(*) FROM jobs WHERE status = 'queued'").fetchone()[0]
            )

    def expired(self, before: float) -> list[str]:
        with self.lock:
            rows = self.db.execute(
                "SELECT id FROM jobs WHERE finished_at IS NOT NULL AND finished_at < ?", (before,)
            ).fetchall()
        return [r[0] for r in rows]

    def delete(self, job_id: str) -> str | None:
        """Delete a job and its events; returns its result directory when no job is left that
        shares it (the caller removes the files), else None."""
        with self.tx() as db:
            row = db.execute("SELECT id, files FROM jobs WHERE id = ?", (job_id,)).fetchone()
            db.execute("DELETE FROM jobs WHERE id = ?", (job_id,))
            db.execute("DELETE FROM events WHERE job_id = ?", (job_id,))
            db.execute("DELETE FROM hook_progress WHERE job_id = ?", (job_id,))
            if row is None:
                return None
            files = row["files"] or row["id"]
            left = db.execute("SELECT COUNT(*) FROM jobs WHERE files = ?", (files,)).fetchone()
        return files if left[0] == 0 else None

    def mean_run_s(self) -> float:
        with self.lock:
            row = self.db.execute(
                "SELECT AVG(finished_at - started_at) FROM (SELECT finished_at, started_at"
                " FROM jobs WHERE status = 'succeeded' ORDER BY finished_at DESC LIMIT 50)"
            ).fetchone()
        return float(row[0] or 1.0)

    # ------------------------------------------------------------------ tenants' jobs

    def tenant_jobs(
        self,
        tenant: str,
        *,
        status: str | None,
        label: tuple[str, str] | None,
        limit: int,
        cursor: str | None,
    ) -> tuple[list[JobRow], str | None]:
        """The tenant's jobs, newest first, ``limit`` at a time after ``cursor``."""
        where, args = ["tenant = ?"], [tenant]
        if cursor:
            at, after = parse_job_cursor(cursor)
            where.append("(created_at < ? OR (created_at = ? AND id < ?))")
            args += [at, at, after]  # type: ignore[list-item]
        if status is not None:
            where.append("status = ?")
            args.append(status)
        if label is not None:
            where.append("json_extract(labels, ?) = ?")
            args += ['$."' + label[0] + '"', label[1]]
        sql = f"SELECT * FROM jobs WHERE {' AND '.join(where)}"
        sql += " ORDER BY created_at DESC, id DESC LIMIT ?"
        with self.lock:
            rows = [row_of(r) for r in self.db.execute(sql, (*args, limit + 1)).fetchall()]
        return job_page(rows, limit)

    def tenant_usage(self, tenant: str) -> TenantUsage:
        with self.lock:
            r = self.db.execute(
                "SELECT SUM(status = 'running'), SUM(status = 'queued'),"
                " SUM(CASE WHEN status = 'succeeded' THEN"
                " COALESCE(json_extract(report, '$.bytes'), 0) ELSE 0 END)"
                " FROM jobs WHERE tenant = ?",
                (tenant,),
            ).fetchone()
        return TenantUsage(int(r[0] or 0), int(r[1] or 0), int(r[2] or 0))
