"""The job store's layout in Redis (``texgen:*`` keys), the fair-share script over it and a
job's hash read back as a row: one hash per job (``texgen:job:ID``, the columns of the SQLite
table), one set per status, a list of events per job, a tenant's sets of queued and running
jobs, and the maps of result keys and shared result directories."""

from __future__ import annotations

import json
import time
from typing import Any

from schemas.jobs import JobStatus
from service.backend.rows import JobRow

P = "texgen"


FRESH = {  # the hash fields of a job just queued that do not depend on the request
    "status": "queued",
    **dict.fromkeys(("attempts", "frames_done", "cancel_requested", "sends"), "0"),
    **dict.fromkeys(("started_at", "finished_at", "report", "error", "deadline"), ""),
    **dict.fromkeys(("heartbeat", "cached_from"), ""),
}


def rkey(*parts: str) -> str:
    return ":".join((P, *parts))


def report_bytes(report: str | None) -> int:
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


def row_of(job_id: str, h: dict[str, str]) -> JobRow:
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


def new_job_hash(job_id: str, now: float, **request: Any) -> dict[str, str]:
    """The hash of a job just queued: ``FRESH`` and the request's fields, as strings."""
    return {
        **FRESH,
        "kind": request["kind"],
        "idem_key": request["idem_key"] or "",
        "body_hash": request["body_hash"],
        "scene": request["scene"],
        "fault": request["fault"] or "",
        "frames_total": str(request["frames_total"]),
        "formats": json.dumps(request["formats"]),
        "texcoords": request["texcoords"],
        "created_at": repr(now),
        "result_key": request["result_key"],
        "files": job_id,
        "tenant": request["tenant"],
        "labels": json.dumps(request["labels"] or {}),
        "cached_from": request.get("cached_from") or "",
    }


def tenant_moved(
    pipe: Any, job_id: str, h: dict[str, str], old: str, new: str, report: str | None
) -> None:
    """Keep the tenant's queued/running sets and stored bytes with a status change."""
    t = h.get("tenant") or "local"
    if old == "queued":
        pipe.zrem(rkey("tqueued", t), job_id)
    if old == "running":
        pipe.srem(rkey("trunning", t), job_id)
    if new == "queued":
        pipe.zadd(rkey("tqueued", t), {job_id: float(h["created_at"])})
    if new == "running":
        pipe.sadd(rkey("trunning", t), job_id)
        pipe.hset(rkey("turns"), t, repr(time.time()))
    if new == "succeeded" and report_bytes(report):
        pipe.incrby(rkey("tbytes", t), report_bytes(report))


def unindex(pipe: Any, job_id: str, h: dict[str, str]) -> None:
    """Take a deleted job (its hash ``h``) out of every set and map that lists it."""
    pipe.srem(rkey("status", h["status"]), job_id)
    t = h.get("tenant") or "local"
    pipe.zrem(rkey("tjobs", t), job_id)
    pipe.zrem(rkey("tqueued", t), job_id)
    pipe.srem(rkey("trunning", t), job_id)
    if h["status"] == "succeeded" and report_bytes(h.get("report")):
        pipe.decrby(rkey("tbytes", t), report_bytes(h.get("report")))
    if h.get("idem_key"):
        pipe.delete(rkey("idem", h["idem_key"]))
    if h.get("result_key"):
        pipe.srem(rkey("result", h["result_key"]), job_id)
