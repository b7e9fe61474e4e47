"""The job table and event log in Redis, for the distributed back-end: the API processes and
every worker share it, so the API is stateless and any number of API processes can run.

One hash per job (the columns of the SQLite table), one set per status (counts, depth), one
list per job for its events. Every state change and its event are one MULTI/EXEC under WATCH
of the job's hash, so a state change is never half-written and never lost between two writers
(a duplicate run's late ``finish`` finds the job terminal and changes nothing).
"""

from __future__ import annotations

import asyncio
import json
import secrets
import time
from collections.abc import Callable
from typing import Any

import redis

from schemas.jobs import JobStatus
from service.backend.distributed.tenants import RedisTenants
from service.backend.distributed.webhooks import RedisWebhooks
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
from service.jobs.presenters import job_path
from service.webhooks import deliveries

P = "texgen"


FRESH = {  # the hash fields of a job just queued that do not depend on the request
    "status": "queued",
    **dict.fromkeys(("attempts", "frames_done", "cancel_requested", "sends"), "0"),
    **dict.fromkeys(("started_at", "finished_at", "report", "error", "deadline"), ""),
    **dict.fromkeys(("heartbeat", "cached_from"), ""),
}


def _k(*parts: str) -> str:
    return ":".join((P, *parts))


def _bytes(report: str | None) -> int:
    """The result bytes a report records (0 for none)."""
    return int(json.loads(report).get("bytes", 0)) if report else 0


# Fair share (DESIGN §18), in one round trip: over the tenants with queued jobs, the one with
# the fewest running jobs (ties: the tenant whose last job started longest ago, never first;
# then the oldest head) that is under its running-jobs quota (its quota hash, else the API's
# default in KEYS[3], "" for none); returns its oldest queued job.
FAIR_PICK = """
local best, best_n, best_turn, best_at
for _, t in ipairs(redis.call('SMEMBERS', KEYS[1])) do
  local head = redis.call('ZRANGE', 'texgen:tqueued:' .. t, 0, 0, 'WITHSCORES')
  if #head > 0 then
    local n = redis.call('SCARD', 'texgen:trunning:' .. t)
    local cap = redis.call('HGET', 'texgen:quota:' .. t, 'running_jobs')
    if not cap or cap == '' then cap = redis.call('HGET', KEYS[3], 'running_jobs') or '' end
    local turn = tonumber(redis.call('HGET', KEYS[2], t) or '0')
    local at = tonumber(head[2])
    if (cap == '' or n < tonumber(cap)) and (not best or n < best_n or
        (n == best_n and (turn < best_turn or (turn == best_turn and at < best_at)))) then
      best, best_n, best_turn, best_at = head[1], n, turn, at
    end
  end
end
return best
"""


class PollingNotifier:
    """The ``Notifier`` interface over a shared store: waiters poll (every 10 ms; a Redis
    read is ~0.1 ms on loopback)."""

    def subscribe(self, job_id: str) -> asyncio.Event:
        return asyncio.Event()

    def unsubscribe(self, job_id: str, event: asyncio.Event) -> None:
        pass

    def notify(self, job_id: str) -> None:
        pass

    async def wait(self, job_id: str, event: asyncio.Event, timeout: float) -> None:
        await asyncio.sleep(min(timeout, 0.01))


def _row(job_id: str, h: dict[str, str]) -> JobRow:
    def f(name: str) -> float | None:
        v = h.get(name)
        return float(v) if v not in (None, "") else None

    return JobRow(
        id=job_id,
        kind=h["kind"],
        idem_key=h.get("idem_key") or None,
        body_hash=h["body_hash"],
        scene=h["scene"],
        fault=h.get("fault") or None,
        status=JobStatus(h["status"]),
        attempts=int(h.get("attempts", 0)),
        frames_done=int(h.get("frames_done", 0)),
        frames_total=int(h["frames_total"]),
        formats=json.loads(h["formats"]),
        texcoords=h["texcoords"],
        created_at=float(h["created_at"]),
        started_at=f("started_at"),
        finished_at=f("finished_at"),
        worker=None,
        cancel_requested=h.get("cancel_requested") == "1",
        report=json.loads(h["report"]) if h.get("report") else None,
        error=json.loads(h["error"]) if h.get("error") else None,
        result_key=h.get("result_key", ""),
        files=h.get("files") or job_id,
        cached_from=h.get("cached_from") or None,
        tenant=h.get("tenant") or "local",
        labels=json.loads(h.get("labels") or "{}"),
    )


class RedisJobStore(RedisTenants, RedisWebhooks):
    def __init__(self, url: str) -> None:
        self.url = url
        self.r: Any = redis.Redis.from_url(url, decode_responses=True)  # str in, str out
        self.notifier = PollingNotifier()
        self.fair_pick = self.r.register_script(FAIR_PICK)
        self._webhook_scripts()

    def close(self) -> None:
        self.r.close()

    # ------------------------------------------------------------------ plumbing

    def _change(
        self,
        job_id: str,
        decide: Callable[[dict[str, str]], tuple[dict[str, str], str, dict[str, Any]] | None],
    ) -> bool:
        """Atomically: read the job, let ``decide`` return (fields, event, data) or None, and
        write the fields, move its status set and append the event."""
        key = _k("job", job_id)

        def tx(pipe: Any) -> bool:
            h = pipe.hgetall(key)
            if not h:
                pipe.multi()
                return False
            out = decide(h)
            made = self._job_hook(pipe, job_id, {**h, **out[0]}, out[1]) if out else []
            pipe.multi()
            if out is None:
                return False
            fields, event, data = out
            if made and made[0]["type"] == "job.progress":
                fields = {**fields, "hook_progress_at": repr(made[0]["created_at"])}
            pipe.hset(key, mapping=fields)
            self._write_deliveries(pipe, made)
            new = fields.get("status")
            if new and new != h["status"]:
                pipe.srem(_k("status", h["status"]), job_id)
                pipe.sadd(_k("status", new), job_id)
                self._tenant_moved(pipe, job_id, h, h["status"], new, fields.get("report"))
                if new in ("succeeded", "failed", "cancelled"):
                    pipe.zadd(_k("finished"), {job_id: float(fields["finished_at"])})
                if new == "succeeded" and h.get("result_key"):
                    pipe.sadd(_k("result", h["result_key"]), job_id)
            if event:
                pipe.rpush(_k("events", job_id), json.dumps({"event": event, "data": data}))
            return True

        result: bool = self.r.transaction(tx, key, value_from_callable=True)
        return result

    def _job_hook(self, pipe: Any, job_id: str, h: dict[str, str], event: str) -> list[Any]:
        """The deliveries a job's event makes for its tenant's endpoints (DESIGN §19), read
        under the change's WATCH and written in its MULTI; ``h``: the job as it is after."""
        if event not in deliveries.JOB_EVENTS:
            return []
        endpoints = self._endpoints(pipe, h.get("tenant") or "local")
        if not endpoints:
            return []
        now = time.time()
        progress_at = float(h["hook_progress_at"]) if h.get("hook_progress_at") else None
        kind = deliveries.job_event(event, progress_at, now)
        if kind is None:
            return []
        text = deliveries.body(kind, deliveries.job_data(_row(job_id, h)), now)
        return deliveries.fan_out(endpoints, kind, job_path(job_id), text, now)

    @staticmethod
    def _tenant_moved(
        pipe: Any, job_id: str, h: dict[str, str], old: str, new: str, report: str | None
    ) -> None:
        """Keep the tenant's queued/running sets and stored bytes with a status change."""
        t = h.get("tenant") or "local"
        if old == "queued":
            pipe.zrem(_k("tqueued", t), job_id)
        if old == "running":
            pipe.srem(_k("trunning", t), job_id)
        if new == "queued":
            pipe.zadd(_k("tqueued", t), {job_id: float(h["created_at"])})
        if new == "running":
            pipe.sadd(_k("trunning", t), job_id)
            pipe.hset(_k("turns"), t, repr(time.time()))
        if new == "succeeded" and _bytes(report):
            pipe.incrby(_k("tbytes", t), _bytes(report))

    # ------------------------------------------------------------------ the store interface

    def events_after(self, job_id: str, seq: int) -> list[Event]:
        items = self.r.lrange(_k("events", job_id), seq, -1)
        out = []
        for i, raw in enumerate(items):
            item = json.loads(raw)
            out.append(Event(seq + i + 1, item["event"], item["data"]))
        return out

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
    ) -> tuple[JobRow, bool]:
        """As ``JobStore.create``. The result key → succeeded jobs map is a set per key
        (``texgen:result:KEY``), and each result directory has the set of jobs that share it
        (``texgen:refs:DIR``); a cache hit is written under WATCH of the source's hash and
        that set, so a concurrent delete of the source cannot leave the new job pointing at
        removed files."""
        job_id = secrets.token_urlsafe(12)
        if idem_key is not None:
            old = self._claim_idem_key(idem_key, job_id, body_hash)
            if old is not None:
                return old, False
        now = time.time()
        fields = {
            **FRESH,
            "kind": kind,
            "idem_key": idem_key or "",
            "body_hash": body_hash,
            "scene": scene,
            "fault": fault or "",
            "frames_total": str(frames_total),
            "formats": json.dumps(formats),
            "texcoords": texcoords,
            "created_at": repr(now),
            "result_key": result_key,
            "files": job_id,
            "tenant": tenant,
            "labels": json.dumps(labels or {}),
        }
        queued_event = json.dumps(
            {"event": "queued", "data": {"status": "queued", "frames_total": frames_total}}
        )
        if use_cache and result_key:
            for source_id in sorted(self.r.smembers(_k("result", result_key))):
                if self._create_cached(job_id, fields, queued_event, source_id, now):
                    row = self.get(job_id)
                    assert row is not None
                    return row, True
        pipe = self.r.pipeline(transaction=True)
        pipe.hset(_k("job", job_id), mapping=fields)
        pipe.sadd(_k("status", "queued"), job_id)
        pipe.sadd(_k("tenants"), tenant)
        pipe.zadd(_k("tjobs", tenant), {job_id: now})
        pipe.zadd(_k("tqueued", tenant), {job_id: now})
        pipe.sadd(_k("refs", job_id), job_id)
        pipe.rpush(_k("events", job_id), queued_event)
        pipe.execute()
        row = self.get(job_id)
        assert row is not None
        return row, True

    def _claim_idem_key(self, idem_key: str, job_id: str, body_hash: str) -> JobRow | None:
        """Bind ``idem_key`` to ``job_id``; if it was bound already, the job it names (raises
        ``IdempotencyConflictError`` when that job's body differs, or is gone)."""
        ikey = _k("idem", idem_key)
        if self.r.set(ikey, job_id, nx=True):
            return None
        old_id = self.r.get(ikey)
        old = self.get(old_id) if old_id else None
        if old is None or old.body_hash != body_hash:
            raise IdempotencyConflictError(idem_key)
        return old

    def _create_cached(
        self, job_id: str, fields: dict[str, str], queued_event: str, source_id: str, now: float
    ) -> bool:
        """Write ``job_id`` as succeeded from ``source_id``'s files, if that job still is a
        succeeded job; False (nothing written) otherwise."""
        skey = _k("job", source_id)

        def tx(pipe: Any) -> bool:
            src = pipe.hgetall(skey)
            if not src or src.get("status") != "succeeded":
                pipe.multi()
                pipe.srem(_k("result", fields["result_key"]), source_id)
                return False
            files = src.get("files") or source_id
            report = json.loads(src["report"]) if src.get("report") else None
            done = {
                **fields,
                "status": "succeeded",
                "started_at": repr(now),
                "finished_at": repr(now),
                "frames_done": fields["frames_total"],
                "files": files,
                "cached_from": source_id,
                "report": json.dumps(cached_report(report, int(fields["frames_total"]))),
            }
            made = self._job_hook(pipe, job_id, done, "succeeded")
            pipe.multi()
            pipe.hset(_k("job", job_id), mapping=done)
            self._write_deliveries(pipe, made)
            pipe.sadd(_k("status", "succeeded"), job_id)
            pipe.sadd(_k("tenants"), fields["tenant"])
            pipe.zadd(_k("tjobs", fields["tenant"]), {job_id: now})
            if _bytes(done["report"]):
                pipe.incrby(_k("tbytes", fields["tenant"]), _bytes(done["report"]))
            pipe.zadd(_k("finished"), {job_id: now})
            pipe.sadd(_k("refs", files), job_id)
            pipe.sadd(_k("result", fields["result_key"]), job_id)
            succeeded = {"status": "succeeded", "cached_from": source_id}
            pipe.rpush(
                _k("events", job_id),
                queued_event,
                json.dumps({"event": "succeeded", "data": succeeded}),
            )
            return True

        ok: bool = self.r.transaction(tx, skey, value_from_callable=True)
        return ok

    def has_result(self, result_key: str) -> bool:
        return bool(self.r.scard(_k("result", result_key)))

    def backfill_tenants(self) -> int:
        """Jobs stored before tenants existed (no ``tenant`` field) become tenant ``local``'s,
        in its sets, so fair share, quotas and the job list see them; returns how many."""
        done = 0
        for status in ("queued", "running", "succeeded", "failed", "cancelled"):
            for job_id in self.r.smembers(_k("status", status)):
                key = _k("job", job_id)
                if self.r.hexists(key, "tenant") or not self.r.exists(key):
                    continue
                created = float(self.r.hget(key, "created_at") or 0.0)
                pipe = self.r.pipeline(transaction=True)
                pipe.hset(key, mapping={"tenant": "local", "labels": "{}"})
                pipe.sadd(_k("tenants"), "local")
                pipe.zadd(_k("tjobs", "local"), {job_id: created})
                if status == "queued":
                    pipe.zadd(_k("tqueued", "local"), {job_id: created})
                if status == "running":
                    pipe.sadd(_k("trunning", "local"), job_id)
                pipe.execute()
                done += 1
        return done

    def get(self, job_id: str) -> JobRow | None:
        h = self.r.hgetall(_k("job", job_id))
        return _row(job_id, h) if h else None

    def field(self, job_id: str, name: str) -> str | None:
        value: str | None = self.r.hget(_k("job", job_id), name)
        return value

    def next_fair(self) -> str | None:
        """The job fair share runs next (DESIGN §18), or None; claim it to run it."""
        job_id: str | None = self.fair_pick(keys=[_k("tenants"), _k("turns"), _k("quota-default")])
        return job_id

    def publish_defaults(self, running_cap: int | None) -> None:
        """The API's default running-jobs quota, where every worker's fair-share pick reads
        it (a worker need not be told the API's quota settings)."""
        value = "" if running_cap is None else str(running_cap)
        self.r.hset(_k("quota-default"), "running_jobs", value)

    def claim(
        self,
        job_id: str,
        worker: str,
        deadline: float,
        *,
        task: str = "",
        queued_only: bool = False,
    ) -> JobRow | None:
        """A worker starts an attempt: running, one more attempt, its hard deadline and the
        task that runs it noted. ``queued_only``: only a queued job (a fair-share pick that
        another worker may have claimed first)."""

        def decide(h: dict[str, str]) -> tuple[dict[str, str], str, dict[str, Any]] | None:
            if h["status"] not in ACTIVE or (queued_only and h["status"] != "queued"):
                return None
            attempts = int(h["attempts"]) + 1
            now = time.time()
            return (
                {
                    "status": "running",
                    "attempts": str(attempts),
                    "frames_done": "0",
                    "started_at": h["started_at"] or repr(now),
                    "deadline": repr(deadline),
                    "heartbeat": repr(now),
                    "worker": worker,
                    "task": task,
                },
                "running",
                {"status": "running", "attempt": attempts},
            )

        return self.get(job_id) if self._change(job_id, decide) else None

    def progress(self, job_id: str, done: int, total: int) -> None:
        def decide(h: dict[str, str]) -> tuple[dict[str, str], str, dict[str, Any]] | None:
            if h["status"] != "running":
                return None
            fields = {"frames_done": str(done), "heartbeat": repr(time.time())}
            return fields, "progress", {"frames_done": done, "frames_total": total}

        self._change(job_id, decide)

    def finish(
        self,
        job_id: str,
        status: JobStatus,
        *,
        report: dict[str, Any] | None = None,
        error: dict[str, Any] | None = None,
    ) -> bool:
        assert status.terminal

        def decide(h: dict[str, str]) -> tuple[dict[str, str], str, dict[str, Any]] | None:
            if h["status"] not in ACTIVE:
                return None
            fields = {
                "status": status.value,
                "finished_at": repr(time.time()),
                "report": json.dumps(report) if report is not None else "",
                "error": json.dumps(error) if error is not None else "",
            }
            if status == JobStatus.succeeded:
                fields["frames_done"] = h["frames_total"]
            data: dict[str, Any] = {"status": status.value}
            if error is not None:
                data["error"] = error
            return fields, status.value, data

        return self._change(job_id, decide)

    def requeue(self, job_id: str, reason: str, *, refund: bool = False) -> bool:
        def decide(h: dict[str, str]) -> tuple[dict[str, str], str, dict[str, Any]] | None:
            if h["status"] != "running":
                return None
            attempts = int(h["attempts"]) - (1 if refund else 0)
            fields = {"status": "queued", "frames_done": "0", "attempts": str(attempts)}
            return fields, "queued", {"status": "queued", "reason": reason}

        return self._change(job_id, decide)

    def request_cancel(self, job_id: str) -> JobRow | None:
        def decide(h: dict[str, str]) -> tuple[dict[str, str], str, dict[str, Any]] | None:
            if h["status"] == "queued":
                fields = {"status": "cancelled", "finished_at": repr(time.time())}
                return fields, "cancelled", {"status": "cancelled"}
            if h["status"] == "running":
                return {"cancel_requested": "1"}, "", {}
            return None

        self._change(job_id, decide)
        return self.get(job_id)

    def mark_sent(self, job_id: str) -> int:
        return int(self.r.hincrby(_k("job", job_id), "sends", 1))

    def recover(self, max_attempts: int) -> list[str]:
        return []  # nothing is lost with the API: the broker holds the queue

    def ids(self, status: str) -> list[str]:
        return sorted(self.r.smembers(_k("status", status)))

    def counts(self) -> dict[str, int]:
        pipe = self.r.pipeline()
        for s in JobStatus:
            pipe.scard(_k("status", s.value))
        return {s.value: int(n) for s, n in zip(JobStatus, pipe.execute(), strict=True)}

    def queued(self) -> int:
        return int(self.r.scard(_k("status", "queued")))

    def expired(self, before: float) -> list[str]:
        return list(self.r.zrangebyscore(_k("finished"), "-inf", before))

    def delete(self, job_id: str) -> str | None:
        """As ``JobStore.delete``: the result directory to remove, when this was the last
        job sharing it."""
        key = _k("job", job_id)

        def tx(pipe: Any) -> str | None:
            h = pipe.hgetall(key)
            files = (h.get("files") or job_id) if h else None
            refs = _k("refs", files) if files else None
            left = pipe.scard(refs) - (1 if pipe.sismember(refs, job_id) else 0) if refs else 0
            pipe.multi()
            if h:
                pipe.srem(_k("status", h["status"]), job_id)
                t = h.get("tenant") or "local"
                pipe.zrem(_k("tjobs", t), job_id)
                pipe.zrem(_k("tqueued", t), job_id)
                pipe.srem(_k("trunning", t), job_id)
                if h["status"] == "succeeded" and _bytes(h.get("report")):
                    pipe.decrby(_k("tbytes", t), _bytes(h.get("report")))
                if h.get("idem_key"):
                    pipe.delete(_k("idem", h["idem_key"]))
                if h.get("result_key"):
                    pipe.srem(_k("result", h["result_key"]), job_id)
            if refs:
                pipe.srem(refs, job_id)
            pipe.delete(key, _k("events", job_id))
            pipe.zrem(_k("finished"), job_id)
            return files if files and left == 0 else None

        gone: str | None = self.r.transaction(tx, key, value_from_callable=True)
        return gone

    def mean_run_s(self) -> float:
        recent = self.r.zrevrange(_k("finished"), 0, 49)
        spans = []
        for job_id in recent:
            row = self.get(job_id)
            if row and row.status == JobStatus.succeeded and row.started_at and row.finished_at:
                spans.append(row.finished_at - row.started_at)
        return sum(spans) / len(spans) if spans else 1.0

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
        """As ``JobStore.tenant_jobs``: newest first from the tenant's sorted set, filtered
        here (a page may read several batches)."""
        hi: Any = "+inf"
        after_id = None
        if cursor:
            hi, after_id = parse_job_cursor(cursor)
        out: list[JobRow] = []
        offset = 0
        while len(out) <= limit:
            ids = self.r.zrevrangebyscore(
                _k("tjobs", tenant), hi, "-inf", start=offset, num=256, withscores=True
            )
            if not ids:
                break
            offset += len(ids)
            for job_id, score in ids:
                if after_id is not None and score == hi and job_id >= after_id:
                    continue
                row = self.get(job_id)
                if row is None or (status is not None and row.status.value != status):
                    continue
                if label is not None and row.labels.get(label[0]) != label[1]:
                    continue
                out.append(row)
                if len(out) > limit:
                    break
        return job_page(out, limit)

    def tenant_usage(self, tenant: str) -> TenantUsage:
        pipe = self.r.pipeline()
        pipe.scard(_k("trunning", tenant))
        pipe.zcard(_k("tqueued", tenant))
        pipe.get(_k("tbytes", tenant))
        running, queued, stored = pipe.execute()
        return TenantUsage(int(running), int(queued), int(stored or 0))
