"""The job table and event log in Redis, for the distributed back-end: the API processes and
every worker share it, so the API is stateless and any number of API processes can run.

One hash per job (the columns of the SQLite table), one set per status (counts, depth), one
list per job for its events. Every state change and its event are one MULTI/EXEC under WATCH
of the job's hash, so a state change is never half-written and never lost between two writers
(a duplicate run's late ``finish`` finds the job terminal and changes nothing).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import redis

from schemas.jobs import JobStatus
from service.backend.distributed.claims import RedisClaims
from service.backend.distributed.create import RedisCreate
from service.backend.distributed.notify import PollingNotifier
from service.backend.distributed.schema import (
    rkey,
    row_of,
    tenant_moved,
    unindex,
)
from service.backend.distributed.tenants import RedisTenants
from service.backend.distributed.webhooks import RedisWebhooks
from service.backend.rows import (
    ACTIVE,
    Event,
    JobRow,
)
from service.jobs.presenters import job_path
from service.webhooks import deliveries


class RedisJobStore(RedisCreate, RedisClaims, RedisTenants, RedisWebhooks):
    def __init__(self, url: str) -> None:
        self.url = url
        self.r: Any = redis.Redis.from_url(url, decode_responses=True)  # str in, str out
        self.notifier = PollingNotifier()
        self._claim_scripts()
        self._create_scripts()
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
        key = rkey("job", job_id)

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
                pipe.srem(rkey("status", h["status"]), job_id)
                pipe.sadd(rkey("status", new), job_id)
                tenant_moved(pipe, job_id, h, (h["status"], new), fields.get("report"), self.now())
                if new in ("succeeded", "failed", "cancelled"):
                    pipe.zadd(rkey("finished"), {job_id: float(fields["finished_at"])})
                if new == "succeeded" and h.get("result_key"):
                    pipe.sadd(rkey("result", h["result_key"]), job_id)
            if event:
                pipe.rpush(rkey("events", job_id), json.dumps({"event": event, "data": data}))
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
        now = self.now()
        progress_at = float(h["hook_progress_at"]) if h.get("hook_progress_at") else None
        kind = deliveries.job_event(event, progress_at, now)
        if kind is None:
            return []
        text = deliveries.body(kind, deliveries.job_data(row_of(job_id, h)), now)
        return deliveries.fan_out(endpoints, kind, job_path(job_id), text, now)

    # ------------------------------------------------------------------ the store interface

    def events_after(self, job_id: str, seq: int) -> list[Event]:
        items = self.r.lrange(rkey("events", job_id), seq, -1)
        out = []
        for i, raw in enumerate(items):
            item = json.loads(raw)
            out.append(Event(seq + i + 1, item["event"], item["data"]))
        return out

    def get(self, job_id: str) -> JobRow | None:
        h = self.r.hgetall(rkey("job", job_id))
        return row_of(job_id, h) if h else None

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
            now = self.now()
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
            fields = {"frames_done": str(done), "heartbeat": repr(self.now())}
            return fields, "progress", {"frames_done": done, "frames_total": total}

        self._change(job_id, decide)

    def finish(
        self,
        job_id: str,
        status: JobStatus,
        *,
        report: dict[str, Any] | None = None,
        error: dict[str, Any] | None = None,
        only_queued: bool = False,
    ) -> bool:
        """The job ends with ``status``, if it is still active (``only_queued``: still
        queued, so no running attempt, elsewhere, is ended under its worker)."""
        assert status.terminal

        def decide(h: dict[str, str]) -> tuple[dict[str, str], str, dict[str, Any]] | None:
            if h["status"] not in ACTIVE or (only_queued and h["status"] != "queued"):
                return None
            fields = {
                "status": status.value,
                "finished_at": repr(self.now()),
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
                fields = {"status": "cancelled", "finished_at": repr(self.now())}
                return fields, "cancelled", {"status": "cancelled"}
            if h["status"] == "running":
                return {"cancel_requested": "1"}, "", {}
            return None

        self._change(job_id, decide)
        return self.get(job_id)

    def recover(self, max_attempts: int) -> list[str]:
        return []  # nothing is lost with the API: the broker holds the queue

    def counts(self) -> dict[str, int]:
        pipe = self.r.pipeline()
        for s in JobStatus:
            pipe.scard(rkey("status", s.value))
        return {s.value: int(n) for s, n in zip(JobStatus, pipe.execute(), strict=True)}

    def queued(self) -> int:
        return int(self.r.scard(rkey("status", "queued")))

    def expired(self, before: float) -> list[str]:
        return list(self.r.zrangebyscore(rkey("finished"), "-inf", before))

    def delete(self, job_id: str) -> str | None:
        """As ``JobStore.delete``: the result directory to remove, when this was the last
        job sharing it."""
        key = rkey("job", job_id)

        def tx(pipe: Any) -> str | None:
            h = pipe.hgetall(key)
            files = (h.get("files") or job_id) if h else None
            refs = rkey("refs", files) if files else None
            left = pipe.scard(refs) - (1 if pipe.sismember(refs, job_id) else 0) if refs else 0
            pipe.multi()
            if h:
                unindex(pipe, job_id, h)
            if refs:
                pipe.srem(refs, job_id)
            pipe.delete(key, rkey("events", job_id))
            pipe.zrem(rkey("finished"), job_id)
            return files if files and left == 0 else None

        gone: str | None = self.r.transaction(tx, key, value_from_callable=True)
        return gone

    def mean_run_s(self) -> float:
        recent = self.r.zrevrange(rkey("finished"), 0, 49)
        spans = []
        for job_id in recent:
            row = self.get(job_id)
            if row and row.status == JobStatus.succeeded and row.started_at and row.finished_at:
                spans.append(row.finished_at - row.started_at)
        return sum(spans) / len(spans) if spans else 1.0
