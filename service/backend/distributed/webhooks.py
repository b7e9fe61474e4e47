"""Webhook endpoints and deliveries in Redis for the distributed back-end (DESIGN §19), the
same interface as ``embedded.webhooks.WebhookTables``: every API process sees the same endpoints,
and the deliveries a job's state change makes are written in that change's MULTI/EXEC
(``store.RedisJobStore._change``), by whichever process — API or worker — made it.

- an endpoint: string ``texgen:wh:ID`` (its record, JSON; secrets too), and sorted set
  ``texgen:twh:TENANT`` of the tenant's endpoints by creation time;
- a delivery: hash ``texgen:dl:ID`` (``status``, ``next_at``, ``lease``, ``record``), sorted set
  ``texgen:whdl:WEBHOOK`` of the endpoint's deliveries by creation time, and sorted set
  ``texgen:dldue`` of every waiting delivery by when it is due (a claimed one: when its lease
  ends, so a sender that died leaves it to another);
- the sweeps whose ``sweep.completed`` is still to come: hash ``texgen:sweeps-open``."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from service.backend.rows import WebhookCapError

DUE = "texgen:dldue"
OPEN_SWEEPS = "texgen:sweeps-open"

# Claim what is due: each delivery due by ARGV[1] (at most ARGV[3]) leased to ARGV[4] until
# ARGV[2]; returns their records.
CLAIM = """
local ids = redis.call('ZRANGEBYSCORE', KEYS[1], '-inf', ARGV[1], 'LIMIT', 0, ARGV[3])
local out = {}
for _, id in ipairs(ids) do
    local k = 'texgen:dl:' .. id
    if redis.call('EXISTS', k) == 1 then
        redis.call('ZADD', KEYS[1], ARGV[2], id)
        redis.call('HSET', k, 'status', 'delivering', 'next_at', ARGV[2], 'lease', ARGV[4])
        table.insert(out, redis.call('HGET', k, 'record'))
    else
        redis.call('ZREM', KEYS[1], id)
    end
end
return out
"""

# A new endpoint (KEYS[1] its record, KEYS[2] the tenant's endpoints) unless the tenant has
# ARGV[1] already: returns -1 when written, else how many it has (DESIGN §28).
PUT_WITHIN_CAP = """
local n = redis.call('ZCARD', KEYS[2])
if n >= tonumber(ARGV[1]) then return n end
redis.call('SET', KEYS[1], ARGV[2])
redis.call('ZADD', KEYS[2], ARGV[3], ARGV[4])
return -1
"""

# Settle an attempt if its lease (ARGV[1]) still holds: the new status, due time and record.
SETTLE = """
if redis.call('HGET', KEYS[1], 'lease') ~= ARGV[1]
    or redis.call('HGET', KEYS[1], 'status') ~= 'delivering' then
    return 0
end
redis.call('HSET', KEYS[1], 'status', ARGV[2], 'next_at', ARGV[3], 'lease', '', 'record', ARGV[4])
if ARGV[2] == 'pending' then
    redis.call('ZADD', KEYS[2], ARGV[3], ARGV[5])
else
    redis.call('ZREM', KEYS[2], ARGV[5])
end
return 1
"""


def _wh(webhook_id: str) -> str:
    return f"texgen:wh:{webhook_id}"


def _dl(delivery_id: str) -> str:
    return f"texgen:dl:{delivery_id}"


def _state(h: dict[str, str]) -> dict[str, Any]:
    """The delivery's record with its hash's own status and due time."""
    row: dict[str, Any] = json.loads(h["record"])
    row["status"] = h["status"]
    row["next_at"] = float(h["next_at"]) if h.get("next_at") else None
    return row


class RedisWebhooks:
    r: Any

    def _webhook_scripts(self) -> None:
        self.claim_script = self.r.register_script(CLAIM)
        self.settle_script = self.r.register_script(SETTLE)
        self.put_within_cap = self.r.register_script(PUT_WITHIN_CAP)

    # ------------------------------------------------------------------ endpoints

    def put_webhook(self, row: dict[str, Any]) -> None:
        pipe = self.r.pipeline(transaction=True)
        pipe.set(_wh(row["id"]), json.dumps(row))
        pipe.zadd(f"texgen:twh:{row['tenant']}", {row["id"]: row["created_at"]})
        pipe.execute()

    def put_webhook_within_cap(self, row: dict[str, Any], cap: int) -> None:
        keys = [_wh(row["id"]), f"texgen:twh:{row['tenant']}"]
        have = self.put_within_cap(
            keys=keys, args=[cap, json.dumps(row), repr(row["created_at"]), row["id"]]
        )
        if int(have) >= 0:
            raise WebhookCapError(int(have))

    def update_webhook(
        self,
        tenant: str | None,
        webhook_id: str,
        change: Callable[[dict[str, Any]], dict[str, Any]],
    ) -> dict[str, Any] | None:
        key = _wh(webhook_id)

        def tx(pipe: Any) -> dict[str, Any] | None:
            raw = pipe.get(key)
            row = json.loads(raw) if raw else None
            pipe.multi()
            if row is None or (tenant is not None and row["tenant"] != tenant):
                return None
            new = change(row)
            pipe.set(key, json.dumps(new))
            return new

        out: dict[str, Any] | None = self.r.transaction(tx, key, value_from_callable=True)
        return out

    def get_webhook(self, tenant: str | None, webhook_id: str) -> dict[str, Any] | None:
        raw = self.r.get(_wh(webhook_id))
        if raw is None:
            return None
        row: dict[str, Any] = json.loads(raw)
        return row if tenant is None or row["tenant"] == tenant else None

    def list_webhooks(self, tenant: str) -> list[dict[str, Any]]:
        return self._endpoints(self.r, tenant, enabled_only=False)

    def _endpoints(
        self, client: Any, tenant: str, enabled_only: bool = True
    ) -> list[dict[str, Any]]:
        """The tenant's endpoints, read with ``client`` (a pipeline under WATCH reads at once)."""
        ids = client.zrange(f"texgen:twh:{tenant}", 0, -1)
        if not ids:
            return []
        rows = [json.loads(raw) for raw in client.mget([_wh(i) for i in ids]) if raw]
        return [r for r in rows if r["enabled"] or not enabled_only]

    def endpoints_of(self, tenant: str) -> list[dict[str, Any]]:
        return self._endpoints(self.r, tenant)

    def delete_webhook(self, tenant: str, webhook_id: str) -> bool:
        listing = f"texgen:whdl:{webhook_id}"

        def tx(pipe: Any) -> bool:
            raw = pipe.get(_wh(webhook_id))
            if raw is None or json.loads(raw)["tenant"] != tenant:
                pipe.multi()
                return False
            ids = pipe.zrange(listing, 0, -1)
            pipe.multi()
            pipe.delete(_wh(webhook_id), listing, *[_dl(i) for i in ids])
            pipe.zrem(f"texgen:twh:{tenant}", webhook_id)
            if ids:
                pipe.zrem(DUE, *ids)
            return True

        out: bool = self.r.transaction(tx, _wh(webhook_id), listing, value_from_callable=True)
        return out

    # ------------------------------------------------------------------ deliveries

    def _write_deliveries(self, pipe: Any, made: list[dict[str, Any]]) -> None:
        for d in made:
            pipe.hset(
                _dl(d["id"]),
                mapping={"status": d["status"], "next_at": repr(d["next_at"]), "lease": "",
                         "record": json.dumps(d)},
            )  # fmt: skip
            pipe.zadd(f"texgen:whdl:{d['webhook']}", {d["id"]: d["created_at"]})
            pipe.zadd(DUE, {d["id"]: d["next_at"]})

    def add_deliveries(self, made: list[dict[str, Any]]) -> None:
        if made:
            pipe = self.r.pipeline(transaction=True)
            self._write_deliveries(pipe, made)
            pipe.execute()

    def claim_deliveries(
        self, now: float, lease_s: float, limit: int, token: str
    ) -> list[dict[str, Any]]:
        raw = self.claim_script(keys=[DUE], args=[repr(now), repr(now + lease_s), limit, token])
        return [json.loads(r) for r in raw]

    def settle_delivery(self, row: dict[str, Any], token: str) -> bool:
        next_at = row["next_at"] if row["next_at"] is not None else ""
        done = self.settle_script(
            keys=[_dl(row["id"]), DUE],
            args=[token, row["status"], repr(next_at) if next_at != "" else "",
                  json.dumps(row), row["id"]],
        )  # fmt: skip
        return bool(done)

    def _delivery(self, tenant: str, webhook_id: str, delivery_id: str) -> dict[str, str] | None:
        h: dict[str, str] = self.r.hgetall(_dl(delivery_id))
        if not h:
            return None
        rec = json.loads(h["record"])
        if rec["webhook"] != webhook_id or rec["tenant"] != tenant:
            return None
        return h

    def get_delivery(self, tenant: str, webhook_id: str, delivery_id: str) -> dict[str, Any] | None:
        h = self._delivery(tenant, webhook_id, delivery_id)
        return _state(h) if h else None

    def deliveries_page(
        self, tenant: str, webhook_id: str, limit: int, cursor: str | None
    ) -> tuple[list[dict[str, Any]], str | None]:
        if self.get_webhook(tenant, webhook_id) is None:
            return [], None
        top, after = "+inf", None
        if cursor:
            top, after = cursor.split("~", 1)
        # newest first: by score, then id descending within a score (as SQLite orders them)
        scored = self.r.zrevrangebyscore(
            f"texgen:whdl:{webhook_id}", top, "-inf", withscores=True, start=0, num=limit + 17
        )
        items: list[dict[str, Any]] = []
        for member, score in scored:
            if after is not None and score == float(top) and member >= after:
                continue
            h = self.r.hgetall(_dl(member))
            if h:
                items.append(_state(h))
            if len(items) > limit:
                break
        page = items[:limit]
        nxt = f"{page[-1]['created_at']!r}~{page[-1]['id']}" if len(items) > limit else None
        return page, nxt

    def retry_delivery(
        self, tenant: str, webhook_id: str, delivery_id: str, now: float
    ) -> dict[str, Any] | None:
        key = _dl(delivery_id)

        def tx(pipe: Any) -> dict[str, Any] | None:
            h = self._delivery(tenant, webhook_id, delivery_id)
            if h is None:
                pipe.multi()
                return None
            row = _state(h)
            pipe.multi()
            if h["status"] != "delivering":
                row.update(status="pending", next_at=now)
                pipe.hset(key, mapping={"status": "pending", "next_at": repr(now),
                                        "record": json.dumps(row)})  # fmt: skip
                pipe.zadd(DUE, {delivery_id: now})
            return row

        out: dict[str, Any] | None = self.r.transaction(tx, key, value_from_callable=True)
        return out

    def drop_delivery(self, delivery_id: str) -> None:
        raw = self.r.hget(_dl(delivery_id), "record")
        pipe = self.r.pipeline(transaction=True)
        pipe.delete(_dl(delivery_id))
        pipe.zrem(DUE, delivery_id)
        if raw:
            pipe.zrem(f"texgen:whdl:{json.loads(raw)['webhook']}", delivery_id)
        pipe.execute()

    def pending_deliveries(self) -> int:
        return int(self.r.zcard(DUE))

    def expire_deliveries(self, before: float) -> int:
        gone = 0
        for key in self.r.scan_iter(match="texgen:whdl:*", count=500):
            for member in self.r.zrangebyscore(key, "-inf", before):
                h = self.r.hgetall(_dl(member))
                if h and h["status"] in ("pending", "delivering"):
                    continue
                pipe = self.r.pipeline(transaction=True)
                pipe.delete(_dl(member))
                pipe.zrem(key, member)
                pipe.execute()
                gone += 1
        return gone

    # ------------------------------------------------------------------ sweeps

    def open_sweep(self, sweep_id: str, tenant: str, at: float) -> None:
        self.r.hsetnx(OPEN_SWEEPS, sweep_id, json.dumps({"tenant": tenant, "at": at}))

    def open_sweeps(self) -> list[tuple[str, str]]:
        items = [(k, json.loads(v)) for k, v in self.r.hgetall(OPEN_SWEEPS).items()]
        items.sort(key=lambda kv: kv[1]["at"])
        return [(k, v["tenant"]) for k, v in items]

    def close_sweep(self, sweep_id: str, made: list[dict[str, Any]]) -> bool:
        def tx(pipe: Any) -> bool:
            if not pipe.hexists(OPEN_SWEEPS, sweep_id):
                pipe.multi()
                return False
            pipe.multi()
            pipe.hdel(OPEN_SWEEPS, sweep_id)
            self._write_deliveries(pipe, made)
            return True

        out: bool = self.r.transaction(tx, OPEN_SWEEPS, value_from_callable=True)
        return out
