"""A new job in the Redis store: queued, or answered at once from a succeeded job's files (a
cache hit). Mixed into ``RedisJobStore``.

A queued job is written by one Lua script that also binds its idempotency key and checks the
tenant's queued-jobs quota (DESIGN §28): the key is never bound to a job that was not
written (a Redis killed between a claim and a write used to leave the key pointing at nothing,
and the client's retry got a 422), and 50 concurrent submits against a quota of 5 make exactly
5 jobs. Its time is Redis ``TIME``: every API process stamps jobs with the same clock."""

from __future__ import annotations

import json
import secrets
from typing import TYPE_CHECKING, Any

from service.backend.distributed.schema import (
    CREATE_QUEUED,
    label_indexes,
    new_job_hash,
    report_bytes,
    rkey,
    status_index,
)
from service.backend.rows import (
    IdempotencyConflictError,
    JobRow,
    QueuedQuotaError,
    cached_report,
)


class RedisCreate:
    r: Any

    if TYPE_CHECKING:

        def get(self, job_id: str) -> JobRow | None: ...
        def now(self) -> float: ...
        def _job_hook(self, pipe: Any, job_id: str, h: dict[str, str], event: str) -> list[Any]: ...
        def _write_deliveries(self, pipe: Any, made: list[dict[str, Any]]) -> None: ...

    def _create_scripts(self) -> None:
        self.create_script = self.r.register_script(CREATE_QUEUED)

    def create(self, **fields: Any) -> tuple[JobRow, bool]:
        """As ``JobStore.create`` (no quota). The result key → succeeded jobs map is a set
        per key (``result:KEY``), and each result directory has the set of jobs that
        share it (``refs:DIR``); a cache hit is written under WATCH of the source's
        hash and that set, so a concurrent delete of the source cannot leave the new job
        pointing at removed files."""
        return self.insert_job_within_quota(None, **fields)

    def insert_job_within_quota(
        self,
        max_queued: int | None,
        *,
        use_cache: bool = False,
        **request: Any,
    ) -> tuple[JobRow, bool]:
        """As ``create``, but a new queued job only while its tenant has fewer than
        ``max_queued`` queued jobs (None: no limit), checked and written in one script;
        ``QueuedQuotaError`` otherwise, nothing written. A cache hit takes no queue room and
        an idempotent replay makes nothing: neither is refused."""
        job_id = secrets.token_urlsafe(12)
        request = {"result_key": "", "idem_key": None, "fault": None, "tenant": "local",
                   "labels": None, **request}  # fmt: skip
        idem_key: str | None = request["idem_key"]
        if idem_key is not None and (old := self._idem_job(idem_key, request["body_hash"])):
            return old, False
        fields = new_job_hash(job_id, 0.0, **request)
        queued = {"status": "queued", "frames_total": int(request["frames_total"])}
        queued_event = json.dumps({"event": "queued", "data": queued})
        result_key = request["result_key"]
        if use_cache and result_key:
            for source_id in sorted(self.r.smembers(rkey("result", result_key))):
                done = self._create_cached(job_id, fields, queued_event, source_id)
                if done == "idem":
                    break  # bound meanwhile: the script below answers with that job
                if done == "ok":
                    return self._row(job_id), True
        return self._create_queued(job_id, fields, queued_event, max_queued)

    def _idem_job(self, idem_key: str, body_hash: str) -> JobRow | None:
        """The job ``idem_key`` names, if it names one; ``IdempotencyConflictError`` when that
        job's body differs."""
        old_id = self.r.get(rkey("idem", idem_key))
        old = self.get(old_id) if old_id else None
        if old is not None and old.body_hash != body_hash:
            raise IdempotencyConflictError(idem_key)
        return old

    def _row(self, job_id: str) -> JobRow:
        row = self.get(job_id)
        assert row is not None
        return row

    def _create_queued(
        self, job_id: str, fields: dict[str, str], queued_event: str, max_queued: int | None
    ) -> tuple[JobRow, bool]:
        tenant, idem_key = fields["tenant"], fields["idem_key"]
        keys = [
            rkey("job", job_id),
            rkey("status", "queued"),
            rkey("tenants"),
            rkey("tjobs", tenant),
            rkey("tqueued", tenant),
            status_index(tenant, "queued"),
            rkey("refs", job_id),
            rkey("events", job_id),
            rkey("idem", idem_key or "-"),
            *label_indexes(tenant, fields["labels"]),
        ]
        pairs = [x for k, v in fields.items() if k != "created_at" for x in (k, v)]
        cap = "" if max_queued is None else str(max_queued)
        args = [tenant, job_id, "1" if idem_key else "0", cap, queued_event, *pairs]
        what, value = self.create_script(keys=keys, args=args)
        if what == "idem":
            old = self.get(value)
            if old is None or old.body_hash != fields["body_hash"]:
                raise IdempotencyConflictError(idem_key)
            return old, False
        if what == "quota":
            raise QueuedQuotaError(int(value))
        return self._row(job_id), True

    def _create_cached(
        self, job_id: str, fields: dict[str, str], queued_event: str, source_id: str
    ) -> str:
        """Write ``job_id`` as succeeded from ``source_id``'s files, if that job still is a
        succeeded job and the idempotency key is still free: ``"ok"``; ``"idem"`` (the key is
        bound now) or ``"gone"`` (the source is not a succeeded job) write nothing."""
        skey = rkey("job", source_id)
        ikey = rkey("idem", fields["idem_key"] or "-")

        def tx(pipe: Any) -> str:
            src = pipe.hgetall(skey)
            if fields["idem_key"] and pipe.exists(ikey):
                pipe.multi()
                return "idem"
            if not src or src.get("status") != "succeeded":
                pipe.multi()
                pipe.srem(rkey("result", fields["result_key"]), source_id)
                return "gone"
            now = self.now()
            done = self._cached_hash(fields, src, source_id, now)
            made = self._job_hook(pipe, job_id, done, "succeeded")
            pipe.multi()
            self._write_cached(pipe, job_id, done, now)
            self._write_deliveries(pipe, made)
            if fields["idem_key"]:
                pipe.set(ikey, job_id)
            succeeded = {"status": "succeeded", "cached_from": source_id}
            pipe.rpush(
                rkey("events", job_id),
                queued_event,
                json.dumps({"event": "succeeded", "data": succeeded}),
            )
            return "ok"

        ok: str = self.r.transaction(tx, skey, ikey, value_from_callable=True)
        return ok

    @staticmethod
    def _cached_hash(
        fields: dict[str, str], src: dict[str, str], source_id: str, now: float
    ) -> dict[str, str]:
        report = json.loads(src["report"]) if src.get("report") else None
        return {
            **fields,
            "status": "succeeded",
            "created_at": repr(now),
            "started_at": repr(now),
            "finished_at": repr(now),
            "frames_done": fields["frames_total"],
            "files": src.get("files") or source_id,
            "cached_from": source_id,
            "report": json.dumps(cached_report(report, int(fields["frames_total"]))),
        }

    @staticmethod
    def _write_cached(pipe: Any, job_id: str, done: dict[str, str], now: float) -> None:
        tenant = done["tenant"]
        pipe.hset(rkey("job", job_id), mapping=done)
        pipe.sadd(rkey("status", "succeeded"), job_id)
        pipe.sadd(rkey("tenants"), tenant)
        for index in (rkey("tjobs", tenant), status_index(tenant, "succeeded")):
            pipe.zadd(index, {job_id: now})
        for index in label_indexes(tenant, done["labels"]):
            pipe.zadd(index, {job_id: now})
        if report_bytes(done["report"]):
            pipe.incrby(rkey("tbytes", tenant), report_bytes(done["report"]))
        pipe.zadd(rkey("finished"), {job_id: now})
        pipe.sadd(rkey("refs", done["files"]), job_id)
        pipe.sadd(rkey("result", done["result_key"]), job_id)
