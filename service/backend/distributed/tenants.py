"""Tenants' records in Redis for the distributed back-end (DESIGN §18), the same interface
as ``embedded.tenants.TenantTables``: every API process reads the same keys, quotas and audit.

- a key: hash ``texgen:key:ID`` (+ sorted set ``texgen:keys`` by creation time);
- a quota override: hash ``texgen:quota:TENANT`` (read by the fair-share script too);
- the audit: stream ``texgen:audit`` (every tenant's) and ``texgen:audit:TENANT``;
- assets a tenant uploaded: hash ``texgen:assets:TENANT`` (asset id → the asset as it
  described it), and who has an asset's bytes: set ``texgen:asset-owners:ID``;
- work asked for: sorted set ``texgen:work:TENANT`` by time (member ``time:nonce:pixels``);
- the tenant's jobs: sorted set ``texgen:tjobs:TENANT`` by creation time (``schema``)."""

from __future__ import annotations

import json
import secrets
from typing import TYPE_CHECKING, Any

from service.backend.distributed.schema import label_index, rkey, status_index
from service.backend.rows import (
    QUOTA_COLUMNS,
    JobRow,
    KeyRow,
    TenantUsage,
    audit_position,
    job_page,
    parse_job_cursor,
)

AUDIT_MAX = 1_000_000  # entries kept per stream (approximately: XADD MAXLEN ~)


def _opt(v: str | None) -> float | None:
    return float(v) if v not in (None, "") else None


class RedisTenants:
    r: Any

    if TYPE_CHECKING:

        def get(self, job_id: str) -> JobRow | None: ...

    # ------------------------------------------------------------------ keys

    def add_key(self, row: KeyRow) -> None:
        pipe = self.r.pipeline(transaction=True)
        pipe.hset(
            f"texgen:key:{row.id}",
            mapping={
                "tenant": row.tenant,
                "scopes": json.dumps(list(row.scopes)),
                "created_at": repr(row.created_at),
                "expires_at": "" if row.expires_at is None else repr(row.expires_at),
                "revoked_at": "",
                "secret_sha256": row.secret_sha256,
            },
        )
        pipe.zadd("texgen:keys", {row.id: row.created_at})
        pipe.execute()

    def get_key(self, key_id: str) -> KeyRow | None:
        h = self.r.hgetall(f"texgen:key:{key_id}")
        if not h:
            return None
        return KeyRow(
            id=key_id,
            tenant=h["tenant"],
            scopes=tuple(json.loads(h["scopes"])),
            created_at=float(h["created_at"]),
            expires_at=_opt(h.get("expires_at")),
            revoked_at=_opt(h.get("revoked_at")),
            secret_sha256=h["secret_sha256"],
        )

    def list_keys(self, tenant: str | None = None) -> list[KeyRow]:
        rows = [self.get_key(k) for k in self.r.zrange("texgen:keys", 0, -1)]
        return [r for r in rows if r is not None and (tenant is None or r.tenant == tenant)]

    def revoke_key(self, key_id: str, at: float) -> KeyRow | None:
        key = f"texgen:key:{key_id}"
        if not self.r.exists(key):
            return None
        if not self.r.hget(key, "revoked_at"):
            self.r.hset(key, "revoked_at", repr(at))
        return self.get_key(key_id)

    # ------------------------------------------------------------------ quotas

    def get_quota(self, tenant: str) -> dict[str, int | None]:
        h = self.r.hgetall(f"texgen:quota:{tenant}")
        return {c: int(h[c]) if h.get(c) else None for c in QUOTA_COLUMNS}

    def set_quota(self, tenant: str, limits: dict[str, int | None]) -> None:
        mapping = {c: "" if limits.get(c) is None else str(limits[c]) for c in QUOTA_COLUMNS}
        self.r.hset(f"texgen:quota:{tenant}", mapping=mapping)

    # ------------------------------------------------------------------ audit

    def audit(self, record: dict[str, Any]) -> None:
        fields = {"record": json.dumps(record)}
        pipe = self.r.pipeline(transaction=True)
        pipe.xadd("texgen:audit", fields, maxlen=AUDIT_MAX, approximate=True)
        pipe.xadd(f"texgen:audit:{record['tenant']}", fields, maxlen=AUDIT_MAX, approximate=True)
        pipe.execute()

    def audit_page(
        self, tenant: str | None, limit: int, cursor: str | None
    ) -> tuple[list[dict[str, Any]], str | None]:
        stream = "texgen:audit" if tenant is None else f"texgen:audit:{tenant}"
        top = "+"
        if cursor:
            at, seq = audit_position(cursor)
            if (at, seq) == (0, 0):
                return [], None  # nothing comes before the first id
            top = f"({at}-{seq}"
        entries = self.r.xrevrange(stream, max=top, min="-", count=limit + 1)
        items = [json.loads(fields["record"]) for _, fields in entries[:limit]]
        nxt = str(entries[limit - 1][0]) if len(entries) > limit else None
        return items, nxt

    # ------------------------------------------------------------------ assets and work

    def own_asset(self, tenant: str, asset: dict[str, Any], at: float) -> bool:
        pipe = self.r.pipeline(transaction=True)
        pipe.hsetnx(f"texgen:assets:{tenant}", asset["id"], json.dumps(asset))
        pipe.sadd(f"texgen:asset-owners:{asset['id']}", tenant)
        new, _ = pipe.execute()
        return bool(new)

    def tenant_asset(self, tenant: str, asset_id: str) -> dict[str, Any] | None:
        raw = self.r.hget(f"texgen:assets:{tenant}", asset_id)
        return json.loads(raw) if raw else None

    def disown_asset(self, tenant: str, asset_id: str) -> int | None:
        pipe = self.r.pipeline(transaction=True)
        pipe.hdel(f"texgen:assets:{tenant}", asset_id)
        pipe.srem(f"texgen:asset-owners:{asset_id}", tenant)
        pipe.scard(f"texgen:asset-owners:{asset_id}")
        gone, _, left = pipe.execute()
        return int(left) if gone else None

    def asset_bytes(self, tenant: str) -> int:
        return sum(int(json.loads(v)["size"]) for v in self.r.hvals(f"texgen:assets:{tenant}"))

    def add_work(self, tenant: str, pixels: int, at: float) -> None:
        key = f"texgen:work:{tenant}"
        pipe = self.r.pipeline(transaction=True)
        pipe.zadd(key, {f"{at!r}:{secrets.token_hex(4)}:{pixels}": at})
        pipe.zremrangebyscore(key, "-inf", at - 2 * 86400.0)
        pipe.execute()

    def work_since(self, tenant: str, since: float) -> list[tuple[float, int]]:
        items = self.r.zrangebyscore(f"texgen:work:{tenant}", since, "+inf", withscores=True)
        return [(float(score), int(member.rsplit(":", 1)[1])) for member, score in items]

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
        """As ``JobStore.tenant_jobs``: newest first from the index of what is asked for —
        the tenant's jobs of that status, or with that label (the smaller of the two when
        both are asked for, the other checked on each row), or all its jobs — kept on every
        state change and delete, so a page reads about ``limit`` rows, not the tenant's all."""
        hi: Any = "+inf"
        after_id = None
        if cursor:
            hi, after_id = parse_job_cursor(cursor)
        index = self._job_index(tenant, status, label)
        out: list[JobRow] = []
        offset = 0
        while len(out) <= limit:
            ids = self.r.zrevrangebyscore(
                index, hi, "-inf", start=offset, num=limit + 1, withscores=True
            )
            if not ids:
                break
            offset += len(ids)
            for job_id, score in ids:
                if after_id is not None and score == hi and job_id >= after_id:
                    continue
                row = self.get(job_id)
                if row is None or (status is not None and row.status.value != status):
                    continue  # moved on between the index and the read
                if label is not None and row.labels.get(label[0]) != label[1]:
                    continue
                out.append(row)
                if len(out) > limit:
                    break
        return job_page(out, limit)

    def _job_index(self, tenant: str, status: str | None, label: tuple[str, str] | None) -> str:
        """The sorted set a job-list query reads."""
        by_status = status_index(tenant, status) if status is not None else None
        by_label = label_index(tenant, *label) if label is not None else None
        if by_status and by_label:
            return min(by_status, by_label, key=lambda k: int(self.r.zcard(k)))
        return by_status or by_label or rkey("tjobs", tenant)

    def tenant_usage(self, tenant: str) -> TenantUsage:
        pipe = self.r.pipeline()
        pipe.scard(rkey("trunning", tenant))
        pipe.zcard(rkey("tqueued", tenant))
        pipe.get(rkey("tbytes", tenant))
        running, queued, stored = pipe.execute()
        return TenantUsage(int(running), int(queued), int(stored or 0))
