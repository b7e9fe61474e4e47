"""Webhook endpoints and deliveries in the embedded back-end's SQLite file (DESIGN §19).

A mixin of ``store.JobStore`` (one file, one connection, one lock): a job's state change and
the deliveries it fans out to are written in one transaction (``_hook``), so an event is
never lost between them and an API restart finds every pending delivery. A sender claims
due deliveries with a lease (a token and a time), so two senders never attempt one at once
and a sender that died mid-attempt leaves it to the next after the lease."""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

from service.backend.rows import WebhookCapError

SCHEMA = """
CREATE TABLE IF NOT EXISTS webhooks (
    id TEXT PRIMARY KEY,
    tenant TEXT NOT NULL,
    created_at REAL NOT NULL,
    enabled INTEGER NOT NULL,
    record TEXT NOT NULL                 -- the endpoint (endpoints.new_endpoint), secrets too
);
CREATE INDEX IF NOT EXISTS webhooks_tenant ON webhooks (tenant, created_at);
CREATE TABLE IF NOT EXISTS deliveries (
    id TEXT PRIMARY KEY,                 -- the webhook-id header
    webhook TEXT NOT NULL,
    tenant TEXT NOT NULL,
    status TEXT NOT NULL,                -- pending, delivering, delivered, failed
    created_at REAL NOT NULL,
    next_at REAL,                        -- due (pending) or lease end (delivering)
    lease TEXT,
    record TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS deliveries_due ON deliveries (status, next_at);
CREATE INDEX IF NOT EXISTS deliveries_webhook ON deliveries (webhook, created_at);
CREATE TABLE IF NOT EXISTS hook_progress (  -- when each job last sent job.progress
    job_id TEXT PRIMARY KEY,
    at REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS open_sweeps (  -- sweeps whose sweep.completed is still to come
    id TEXT PRIMARY KEY,
    tenant TEXT NOT NULL,
    created_at REAL NOT NULL
);
"""


def _load(r: sqlite3.Row) -> dict[str, Any]:
    row: dict[str, Any] = json.loads(r["record"])
    return row


class WebhookTables:
    db: sqlite3.Connection
    lock: threading.RLock

    def tx(self) -> AbstractContextManager[sqlite3.Connection]:
        raise NotImplementedError  # JobStore's: one write transaction

    def _webhook_schema(self) -> None:
        self.db.executescript(SCHEMA)

    # ------------------------------------------------------------------ endpoints

    def put_webhook_within_cap(self, row: dict[str, Any], cap: int) -> None:
        """As ``put_webhook`` for a new endpoint, unless its tenant has ``cap`` already
        (``WebhookCapError``): the count and the insert in one write transaction."""
        with self.tx() as db:
            (n,) = db.execute(
                "SELECT COUNT(*) FROM webhooks WHERE tenant = ?", (row["tenant"],)
            ).fetchone()
            if n >= cap:
                raise WebhookCapError(int(n))
            db.execute(
                "INSERT INTO webhooks VALUES (?, ?, ?, ?, ?)",
                (row["id"], row["tenant"], row["created_at"], int(row["enabled"]),
                 json.dumps(row)),
            )  # fmt: skip

    def put_webhook(self, row: dict[str, Any]) -> None:
        """Insert or replace an endpoint."""
        with self.tx() as db:
            db.execute(
                "INSERT OR REPLACE INTO webhooks VALUES (?, ?, ?, ?, ?)",
                (row["id"], row["tenant"], row["created_at"], int(row["enabled"]),
                 json.dumps(row)),
            )  # fmt: skip

    def update_webhook(
        self,
        tenant: str | None,
        webhook_id: str,
        change: Callable[[dict[str, Any]], dict[str, Any]],
    ) -> dict[str, Any] | None:
        """Read, change and write an endpoint in one transaction (``tenant``'s, when given);
        None: there is no such endpoint (nothing is written)."""
        with self.tx() as db:
            r = db.execute("SELECT * FROM webhooks WHERE id = ?", (webhook_id,)).fetchone()
            if r is None or (tenant is not None and r["tenant"] != tenant):
                return None
            row = change(_load(r))
            db.execute(
                "UPDATE webhooks SET enabled = ?, record = ? WHERE id = ?",
                (int(row["enabled"]), json.dumps(row), webhook_id),
            )
        return row

    def get_webhook(self, tenant: str | None, webhook_id: str) -> dict[str, Any] | None:
        """The endpoint (``tenant``'s, when given), or None."""
        with self.lock:
            r = self.db.execute("SELECT * FROM webhooks WHERE id = ?", (webhook_id,)).fetchone()
        if r is None or (tenant is not None and r["tenant"] != tenant):
            return None
        return _load(r)

    def list_webhooks(self, tenant: str) -> list[dict[str, Any]]:
        with self.lock:
            rows = self.db.execute(
                "SELECT * FROM webhooks WHERE tenant = ? ORDER BY created_at", (tenant,)
            ).fetchall()
        return [_load(r) for r in rows]

    def delete_webhook(self, tenant: str, webhook_id: str) -> bool:
        """Remove the endpoint and its deliveries; False: the tenant has no such endpoint."""
        with self.tx() as db:
            cur = db.execute(
                "DELETE FROM webhooks WHERE id = ? AND tenant = ?", (webhook_id, tenant)
            )
            if cur.rowcount:
                db.execute("DELETE FROM deliveries WHERE webhook = ?", (webhook_id,))
        return bool(cur.rowcount)

    # ------------------------------------------------------------------ deliveries

    def _tenant_endpoints(self, db: sqlite3.Connection, tenant: str) -> list[dict[str, Any]]:
        rows = db.execute(
            "SELECT * FROM webhooks WHERE tenant = ? AND enabled = 1", (tenant,)
        ).fetchall()
        return [_load(r) for r in rows]

    def _insert_deliveries(self, db: sqlite3.Connection, made: list[dict[str, Any]]) -> None:
        db.executemany(
            "INSERT INTO deliveries VALUES (?, ?, ?, ?, ?, ?, NULL, ?)",
            [(d["id"], d["webhook"], d["tenant"], d["status"], d["created_at"], d["next_at"],
              json.dumps(d)) for d in made],
        )  # fmt: skip

    def add_deliveries(self, made: list[dict[str, Any]]) -> None:
        if made:
            with self.tx() as db:
                self._insert_deliveries(db, made)

    def endpoints_of(self, tenant: str) -> list[dict[str, Any]]:
        """The tenant's enabled endpoints."""
        with self.lock:
            return self._tenant_endpoints(self.db, tenant)

    def claim_deliveries(
        self, now: float, lease_s: float, limit: int, token: str
    ) -> list[dict[str, Any]]:
        """Up to ``limit`` deliveries due now (pending, or delivering with a lapsed lease),
        leased to ``token`` until ``now + lease_s``, oldest due first."""
        with self.tx() as db:
            rows = db.execute(
                "SELECT * FROM deliveries WHERE status IN ('pending', 'delivering')"
                " AND next_at <= ? ORDER BY next_at LIMIT ?",
                (now, limit),
            ).fetchall()
            db.executemany(
                "UPDATE deliveries SET status = 'delivering', next_at = ?, lease = ? WHERE id = ?",
                [(now + lease_s, token, r["id"]) for r in rows],
            )
        return [_load(r) for r in rows]

    def settle_delivery(self, row: dict[str, Any], token: str) -> bool:
        """Write an attempt's outcome (``row``: the delivery with its new status, attempts,
        next_at…) if ``token`` still holds its lease; False: it does not (nothing written)."""
        with self.tx() as db:
            cur = db.execute(
                "UPDATE deliveries SET status = ?, next_at = ?, lease = NULL, record = ?"
                " WHERE id = ? AND lease = ? AND status = 'delivering'",
                (row["status"], row["next_at"], json.dumps(row), row["id"], token),
            )
        return bool(cur.rowcount)

    def get_delivery(self, tenant: str, webhook_id: str, delivery_id: str) -> dict[str, Any] | None:
        with self.lock:
            r = self.db.execute(
                "SELECT * FROM deliveries WHERE id = ? AND webhook = ? AND tenant = ?",
                (delivery_id, webhook_id, tenant),
            ).fetchone()
        return self._with_state(r) if r else None

    @staticmethod
    def _with_state(r: sqlite3.Row) -> dict[str, Any]:
        """The record with the row's own status and due time (a claim changes only those)."""
        row = _load(r)
        row["status"], row["next_at"] = r["status"], r["next_at"]
        return row

    def deliveries_page(
        self, tenant: str, webhook_id: str, limit: int, cursor: str | None
    ) -> tuple[list[dict[str, Any]], str | None]:
        """The endpoint's deliveries, newest first (cursor: ``created_at~id``)."""
        where, args = "webhook = ? AND tenant = ?", [webhook_id, tenant]
        if cursor:
            at, after = cursor.split("~", 1)
            where += " AND (created_at < ? OR (created_at = ? AND id < ?))"
            args += [at, at, after]
        with self.lock:
            rows = self.db.execute(
                f"SELECT * FROM deliveries WHERE {where} ORDER BY created_at DESC, id DESC LIMIT ?",
                (*args, limit + 1),
            ).fetchall()
        items = [self._with_state(r) for r in rows[:limit]]
        nxt = f"{items[-1]['created_at']!r}~{items[-1]['id']}" if len(rows) > limit else None
        return items, nxt

    def retry_delivery(
        self, tenant: str, webhook_id: str, delivery_id: str, now: float
    ) -> dict[str, Any] | None:
        """Make a delivered or failed (or waiting) delivery due now; one being attempted is
        left as it is. None: no such delivery of the tenant's endpoint."""
        with self.tx() as db:
            r = db.execute(
                "SELECT * FROM deliveries WHERE id = ? AND webhook = ? AND tenant = ?",
                (delivery_id, webhook_id, tenant),
            ).fetchone()
            if r is None:
                return None
            if r["status"] != "delivering":
                row = {**_load(r), "status": "pending", "next_at": now}
                db.execute(
                    "UPDATE deliveries SET status = 'pending', next_at = ?, record = ?"
                    " WHERE id = ?",
                    (now, json.dumps(row), delivery_id),
                )
            r = db.execute("SELECT * FROM deliveries WHERE id = ?", (delivery_id,)).fetchone()
        return self._with_state(r)

    def drop_delivery(self, delivery_id: str) -> None:
        """Forget a delivery whose endpoint is gone."""
        with self.tx() as db:
            db.execute("DELETE FROM deliveries WHERE id = ?", (delivery_id,))

    def pending_deliveries(self) -> int:
        with self.lock:
            r = self.db.execute(
                "SELECT COUNT(*) FROM deliveries WHERE status IN ('pending', 'delivering')"
            ).fetchone()
        return int(r[0])

    def expire_deliveries(self, before: float) -> int:
        """Forget delivered and failed deliveries made before ``before`` (retention)."""
        with self.tx() as db:
            cur = db.execute(
                "DELETE FROM deliveries WHERE status IN ('delivered', 'failed') AND created_at < ?",
                (before,),
            )
        return int(cur.rowcount)

    # ------------------------------------------------------------------ progress, sweeps

    def _progress_at(self, db: sqlite3.Connection, job_id: str) -> float | None:
        r = db.execute("SELECT at FROM hook_progress WHERE job_id = ?", (job_id,)).fetchone()
        return float(r[0]) if r else None

    def _progress_sent(self, db: sqlite3.Connection, job_id: str, at: float) -> None:
        db.execute("INSERT OR REPLACE INTO hook_progress VALUES (?, ?)", (job_id, at))

    def open_sweep(self, sweep_id: str, tenant: str, at: float) -> None:
        with self.tx() as db:
            db.execute("INSERT OR IGNORE INTO open_sweeps VALUES (?, ?, ?)", (sweep_id, tenant, at))

    def open_sweeps(self) -> list[tuple[str, str]]:
        with self.lock:
            rows = self.db.execute("SELECT id, tenant FROM open_sweeps ORDER BY created_at")
            return [(r[0], r[1]) for r in rows.fetchall()]

    def close_sweep(self, sweep_id: str, made: list[dict[str, Any]]) -> bool:
        """Take the sweep off the open list and add its deliveries, once: False when another
        sender closed it first (nothing written)."""
        with self.tx() as db:
            cur = db.execute("DELETE FROM open_sweeps WHERE id = ?", (sweep_id,))
            if cur.rowcount:
                self._insert_deliveries(db, made)
        return bool(cur.rowcount)
