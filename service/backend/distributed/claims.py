"""What the Celery side reads and writes in Redis besides the job store interface: the fair
share pick, a job's fields, its sends and heartbeats, which job a ticket runs, the workers that
take no job yet and the tickets waiting in the broker. Here, not in ``tasks`` or ``queue``, so
the key layout stays in the distributed store (DESIGN §23)."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from schemas.jobs import JobStatus
from service.backend.distributed.schema import FAIR_PICK, label_indexes, rkey, status_index
from service.backend.rows import JobRow

UNREADY = rkey("unready:")
"""+ a worker's name: why it takes no jobs yet (DESIGN §20)."""
RENDERER = rkey("renderer:")
"""+ a worker's name: its children's GL renderer string (DESIGN §25: /readyz's key)."""


class RedisClaims:
    """Mixed into ``RedisJobStore``."""

    r: Any
    get: Callable[[str], JobRow | None]

    def _claim_scripts(self) -> None:
        self.fair_pick = self.r.register_script(FAIR_PICK)

    def backfill_tenants(self) -> int:
        """Jobs stored before tenants existed (no ``tenant`` field) become tenant ``local``'s,
        in its sets, so fair share, quotas and the job list see them; returns how many."""
        done = 0
        for status in ("queued", "running", "succeeded", "failed", "cancelled"):
            for job_id in self.r.smembers(rkey("status", status)):
                key = rkey("job", job_id)
                if self.r.hexists(key, "tenant") or not self.r.exists(key):
                    continue
                created = float(self.r.hget(key, "created_at") or 0.0)
                pipe = self.r.pipeline(transaction=True)
                pipe.hset(key, mapping={"tenant": "local", "labels": "{}"})
                pipe.sadd(rkey("tenants"), "local")
                pipe.zadd(rkey("tjobs", "local"), {job_id: created})
                if status == "queued":
                    pipe.zadd(rkey("tqueued", "local"), {job_id: created})
                if status == "running":
                    pipe.sadd(rkey("trunning", "local"), job_id)
                pipe.execute()
                done += 1
        return done

    def backfill_indexes(self) -> int:
        """Jobs stored before the job list's per-status and per-label indexes existed go into
        them, once (``texgen:indexed``); returns how many."""
        if self.r.get(rkey("indexed")) == "1":
            return 0
        done = 0
        for status in ("queued", "running", "succeeded", "failed", "cancelled"):
            for job_id in self.r.smembers(rkey("status", status)):
                h = self.r.hmget(rkey("job", job_id), "tenant", "created_at", "labels")
                if h[1] is None:
                    continue
                t, at = h[0] or "local", float(h[1])
                pipe = self.r.pipeline(transaction=False)
                for index in (status_index(t, status), *label_indexes(t, h[2])):
                    pipe.zadd(index, {job_id: at})
                pipe.execute()
                done += 1
        self.r.set(rkey("indexed"), "1")
        return done

    def field(self, job_id: str, name: str) -> str | None:
        value: str | None = self.r.hget(rkey("job", job_id), name)
        return value

    def next_fair(self) -> str | None:
        """The job fair share runs next (DESIGN §18), or None; claim it to run it."""
        job_id: str | None = self.fair_pick(
            keys=[rkey("tenants"), rkey("turns"), rkey("quota-default")]
        )
        return job_id

    def publish_defaults(self, running_cap: int | None) -> None:
        """The API's default running-jobs quota, where every worker's fair-share pick reads
        it (a worker need not be told the API's quota settings)."""
        value = "" if running_cap is None else str(running_cap)
        self.r.hset(rkey("quota-default"), "running_jobs", value)

    def mark_sent(self, job_id: str) -> int:
        return int(self.r.hincrby(rkey("job", job_id), "sends", 1))

    def ids(self, status: str) -> list[str]:
        return sorted(self.r.smembers(rkey("status", status)))

    def now(self) -> float:
        """The store's clock, Redis ``TIME`` (DESIGN §28: leases, deadlines and rolling windows
        read one clock, whichever host writes or reads them)."""
        seconds, micros = self.r.time()
        return float(seconds) + float(micros) / 1e6

    def heartbeat(self, job_id: str) -> None:
        """The running job's task is alive (the reaper requeues one silent for ``lease_s``)."""
        self.r.hset(rkey("job", job_id), "heartbeat", repr(self.now()))

    def ticket_job(self, task_id: str) -> str | None:
        """The job a ticket (a Celery task) claimed last, if it claimed one."""
        job_id: str | None = self.r.get(rkey("ticket", task_id))
        return job_id

    def set_ticket_job(self, task_id: str, job_id: str, ttl_s: int) -> None:
        self.r.set(rkey("ticket", task_id), job_id, ex=ttl_s)

    def set_unready(self, name: str, pid: int, error: str, ttl_s: int) -> None:
        """Worker ``name`` takes no job yet, because of ``error`` (for ``ttl_s``)."""
        self.r.set(UNREADY + name, json.dumps({"pid": pid, "error": error}), ex=ttl_s)

    def has_result(self, result_key: str) -> bool:
        return bool(self.r.scard(rkey("result", result_key)))

    def cache_source(self, result_key: str) -> JobRow | None:
        """The latest succeeded job with this result key, if any (DESIGN §25: a cache hit
        whose comparison a worker runs)."""
        rows = [self.get(j) for j in self.r.smembers(rkey("result", result_key))]
        done = [r for r in rows if r is not None and r.status == JobStatus.succeeded]
        return max(done, key=lambda r: r.finished_at or 0.0, default=None)

    def set_renderer(self, name: str, gl: str, ttl_s: int) -> None:
        """Worker ``name``'s children render on ``gl`` (a child says so as it starts)."""
        self.r.set(RENDERER + name, gl, ex=ttl_s)

    def renderer_of(self, name: str) -> str | None:
        raw = self.r.get(RENDERER + name)
        return raw.decode() if isinstance(raw, bytes) else raw

    def clear_unready(self, name: str) -> None:
        self.r.delete(UNREADY + name)

    def unready(self) -> list[tuple[str, dict[str, Any]]]:
        """Every worker that takes no job yet: its name and ``{"pid", "error"}``."""
        out = []
        for key in self.r.scan_iter(f"{UNREADY}*", count=100):
            raw = self.r.get(key)
            if raw:
                out.append((key.removeprefix(UNREADY), json.loads(raw)))
        return out

    def backlog(self, queue: str) -> int:
        """The tasks waiting in the broker's list for ``queue`` (Celery's key, not ours)."""
        return int(self.r.llen(queue))
