"""Tenants' tables in the embedded back-end's SQLite file (DESIGN §18): keys, quota overrides,
the audit log, which tenant uploaded which asset, and the work each tenant asked for.

A mixin of ``store.JobStore`` (one file, one connection, one lock): the fair-share claim
joins the quota table with the job table in one statement."""

from __future__ import annotations

import json
import sqlite3
import threading
from contextlib import AbstractContextManager
from typing import Any

from service.backend.rows import QUOTA_COLUMNS, JobRow, KeyRow, QueuedQuotaError, audit_position

SCHEMA = """
CREATE TABLE IF NOT EXISTS api_keys (
    id TEXT PRIMARY KEY,
    tenant TEXT NOT NULL,
    scopes TEXT NOT NULL,
    created_at REAL NOT NULL,
    expires_at REAL,
    revoked_at REAL,
    secret_sha256 TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS quotas (
    tenant TEXT PRIMARY KEY,
    running_jobs INTEGER,
    queued_jobs INTEGER,
    work_pixels_24h INTEGER,
    stored_bytes INTEGER
);
CREATE TABLE IF NOT EXISTS audit (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    time REAL NOT NULL,
    tenant TEXT NOT NULL,
    key_id TEXT,
    action TEXT NOT NULL,
    resource TEXT NOT NULL,
    status INTEGER NOT NULL,
    request_id TEXT
);
CREATE INDEX IF NOT EXISTS audit_tenant ON audit (tenant, seq);
CREATE TABLE IF NOT EXISTS asset_owners (  -- each tenant's own record of what it uploaded
    tenant TEXT NOT NULL,
    asset_id TEXT NOT NULL,
    size INTEGER NOT NULL,
    created_at REAL NOT NULL,
    info TEXT NOT NULL,                  -- the asset as this tenant uploaded it (its media type)
    PRIMARY KEY (tenant, asset_id)
);
CREATE INDEX IF NOT EXISTS asset_owners_id ON asset_owners (asset_id);
CREATE TABLE IF NOT EXISTS work (
    tenant TEXT NOT NULL,
    at REAL NOT NULL,
    pixels INTEGER NOT NULL
);
CREATE INDEX IF NOT EXISTS work_tenant ON work (tenant, at);
CREATE TABLE IF NOT EXISTS turns (  -- when each tenant's last job started (fair share's ties)
    tenant TEXT PRIMARY KEY,
    last_start REAL NOT NULL
);
"""


def _key(r: sqlite3.Row) -> KeyRow:
    return KeyRow(
        id=r["id"],
        tenant=r["tenant"],
        scopes=tuple(json.loads(r["scopes"])),
        created_at=r["created_at"],
        expires_at=r["expires_at"],
        revoked_at=r["revoked_at"],
        secret_sha256=r["secret_sha256"],
    )


class TenantTables:
    db: sqlite3.Connection
    lock: threading.RLock

    def tx(self) -> AbstractContextManager[sqlite3.Connection]:
        raise NotImplementedError  # JobStore's: one write transaction

    def _tenant_schema(self) -> None:
        self.db.executescript(SCHEMA)

    create: Any  # JobStore's (with its max_queued)

    # ------------------------------------------------------------------ quotas at insert

    def insert_job_within_quota(self, max_queued: int | None, **fields: Any) -> tuple[JobRow, bool]:
        """As ``create``, refused (``QueuedQuotaError``) when the tenant has ``max_queued``
        queued jobs: counted in ``create``'s BEGIN IMMEDIATE transaction (DESIGN §28)."""
        made: tuple[JobRow, bool] = self.create(**fields, max_queued=max_queued)
        return made

    @staticmethod
    def _within_queued_quota(db: sqlite3.Connection, tenant: str, max_queued: int) -> None:
        (n,) = db.execute(
            "SELECT COUNT(*) FROM jobs WHERE tenant = ? AND status = 'queued'", (tenant,)
        ).fetchone()
        if n >= max_queued:
            raise QueuedQuotaError(int(n))

    # ------------------------------------------------------------------ keys

    def add_key(self, row: KeyRow) -> None:
        with self.tx() as db:
            db.execute(
                "INSERT INTO api_keys VALUES (?, ?, ?, ?, ?, ?, ?)",
                (row.id, row.tenant, json.dumps(list(row.scopes)), row.created_at,
                 row.expires_at, row.revoked_at, row.secret_sha256),
            )  # fmt: skip

    def get_key(self, key_id: str) -> KeyRow | None:
        with self.lock:
            r = self.db.execute("SELECT * FROM api_keys WHERE id = ?", (key_id,)).fetchone()
        return _key(r) if r else None

    def list_keys(self, tenant: str | None = None) -> list[KeyRow]:
        with self.lock:
            if tenant is None:
                rows = self.db.execute("SELECT * FROM api_keys ORDER BY created_at").fetchall()
            else:
                rows = self.db.execute(
                    "SELECT * FROM api_keys WHERE tenant = ? ORDER BY created_at", (tenant,)
                ).fetchall()
        return [_key(r) for r in rows]

    def revoke_key(self, key_id: str, at: float) -> KeyRow | None:
        with self.tx() as db:
            db.execute(
                "UPDATE api_keys SET revoked_at = COALESCE(revoked_at, ?) WHERE id = ?",
                (at, key_id),
            )
            r = db.execute("SELECT * FROM api_keys WHERE id = ?", (key_id,)).fetchone()
        return _key(r) if r else None

    # ------------------------------------------------------------------ quotas

    def get_quota(self, tenant: str) -> dict[str, int | None]:
        with self.lock:
            r = self.db.execute("SELECT * FROM quotas WHERE tenant = ?", (tenant,)).fetchone()
        return {c: (r[c] if r else None) for c in QUOTA_COLUMNS}

    def set_quota(self, tenant: str, limits: dict[str, int | None]) -> None:
        with self.tx() as db:
            db.execute(
                "INSERT OR REPLACE INTO quotas VALUES (?, ?, ?, ?, ?)",
                (tenant, *(limits.get(c) for c in QUOTA_COLUMNS)),
            )

    # ------------------------------------------------------------------ audit

    def audit(self, record: dict[str, Any]) -> None:
        with self.tx() as db:
            db.execute(
                "INSERT INTO audit (time, tenant, key_id, action, resource, status, request_id)"
                " VALUES (:time, :tenant, :key_id, :action, :resource, :status, :request_id)",
                record,
            )

    def audit_page(
        self, tenant: str | None, limit: int, cursor: str | None
    ) -> tuple[list[dict[str, Any]], str | None]:
        """Newest first; ``tenant`` None: every tenant's (admin)."""
        seq = audit_position(cursor)[0] if cursor else 2**62
        where, args = "seq < ?", [seq]
        if tenant is not None:
            where, args = where + " AND tenant = ?", [seq, tenant]  # type: ignore[list-item]
        with self.lock:
            rows = self.db.execute(
                f"SELECT * FROM audit WHERE {where} ORDER BY seq DESC LIMIT ?", (*args, limit + 1)
            ).fetchall()
        items = [dict(r) for r in rows[:limit]]
        nxt = str(items[-1]["seq"]) if len(rows) > limit else None
        return items, nxt

    # ------------------------------------------------------------------ assets and work

    def own_asset(self, tenant: str, asset: dict[str, Any], at: float) -> bool:
        """Record that ``tenant`` uploaded these bytes, as it described them (``asset``: id,
        size, media type, format, kind); False when it had already."""
        with self.tx() as db:
            cur = db.execute(
                "INSERT OR IGNORE INTO asset_owners VALUES (?, ?, ?, ?, ?)",
                (tenant, asset["id"], asset["size"], at, json.dumps(asset)),
            )
        return bool(cur.rowcount)

    def tenant_asset(self, tenant: str, asset_id: str) -> dict[str, Any] | None:
        """The asset as ``tenant`` uploaded it, or None: it did not."""
        with self.lock:
            r = self.db.execute(
                "SELECT info FROM asset_owners WHERE tenant = ? AND asset_id = ?",
                (tenant, asset_id),
            ).fetchone()
        return json.loads(r[0]) if r else None

    def disown_asset(self, tenant: str, asset_id: str) -> int | None:
        """Forget ``tenant``'s upload; how many tenants still have the bytes (None: this one
        had not uploaded them)."""
        with self.tx() as db:
            cur = db.execute(
                "DELETE FROM asset_owners WHERE tenant = ? AND asset_id = ?", (tenant, asset_id)
            )
            if not cur.rowcount:
                return None
            left = db.execute(
                "SELECT COUNT(*) FROM asset_owners WHERE asset_id = ?", (asset_id,)
            ).fetchone()
        return int(left[0])

    def asset_bytes(self, tenant: str) -> int:
        with self.lock:
            r = self.db.execute(
                "SELECT COALESCE(SUM(size), 0) FROM asset_owners WHERE tenant = ?", (tenant,)
            ).fetchone()
        return int(r[0])

    def add_work(self, tenant: str, pixels: int, at: float) -> None:
        with self.tx() as db:
            db.execute("INSERT INTO work VALUES (?, ?, ?)", (tenant, at, pixels))
            db.execute("DELETE FROM work WHERE at < ?", (at - 2 * 86400.0,))

    def work_since(self, tenant: str, since: float) -> list[tuple[float, int]]:
        """(time, pixels) of the work asked for since ``since``, oldest first."""
        with self.lock:
            rows = self.db.execute(
                "SELECT at, pixels FROM work WHERE tenant = ? AND at >= ? ORDER BY at",
                (tenant, since),
            ).fetchall()
        return [(float(r[0]), int(r[1])) for r in rows]
