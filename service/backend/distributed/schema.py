"""The job store's layout in Redis (``texgen:*`` keys), the fair-share script over it and a
job's hash read back as a row: one hash per job (``texgen:job:ID``, the columns of the SQLite
table), one set per status, a list of events per job, a tenant's sets of queued and running
jobs, and the maps of result keys and shared result directories."""

from __future__ import annotations

import json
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


def status_index(tenant: str, status: str) -> str:
    """The tenant's jobs of one status, by creation time (the job list's ``status`` filter)."""
    return rkey("tstatus", tenant, status)


def label_index(tenant: str, name: str, value: str) -> str:
    """The tenant's jobs with one label, by creation time (the job list's ``label`` filter)."""
    return rkey("tlabel", tenant, json.dumps([name, value], separators=(",", ":")))


def label_indexes(tenant: str, labels: str | None) -> list[str]:
    """The label indexes of a job whose ``labels`` field (JSON) is ``labels``."""
    return [label_index(tenant, k, v) for k, v in json.loads(labels or "{}").items()]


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


# A queued job written (``create.RedisCreate``): its idempotency key, its tenant's queued-jobs
# quota and the insert in one script (DESIGN §28).
# KEYS: 1 the job's hash, 2 status:queued, 3 tenants, 4 tjobs:T, 5 tqueued:T,
# 6 tstatus:T:queued, 7 refs:ID, 8 events:ID, 9 the idempotency key (bound only when ARGV[3]
# is '1'), 10… the job's label indexes. ARGV: 1 the tenant, 2 the job's id, 3 '1' with an
# idempotency key, 4 the queued-jobs cap ('' for none), 5 the queued event, 6… the hash's
# fields and values (created_at is the script's). Returns {'idem', id of the job the key
# names}, {'quota', the tenant's queued jobs} or {'ok', created_at}.
CREATE_QUEUED = """
if ARGV[3] == '1' then
  local old = redis.call('GET', KEYS[9])
  if old and redis.call('EXISTS', 'texgen:job:' .. old) == 1 then return {'idem', old} end
end
if ARGV[4] ~= '' then
  local n = redis.call('ZCARD', KEYS[5])
  if n >= tonumber(ARGV[4]) then return {'quota', tostring(n)} end
end
local t = redis.call('TIME')
local at = string.format('%d.%06d', tonumber(t[1]), tonumber(t[2]))
redis.call('HSET', KEYS[1], 'created_at', at, unpack(ARGV, 6))
redis.call('SADD', KEYS[2], ARGV[2])
redis.call('SADD', KEYS[3], ARGV[1])
for i = 4, 6 do redis.call('ZADD', KEYS[i], at, ARGV[2]) end
for i = 10, #KEYS do redis.call('ZADD', KEYS[i], at, ARGV[2]) end
redis.call('SADD', KEYS[7], ARGV[2])
redis.call('RPUSH', KEYS[8], ARGV[5])
if ARGV[3] == '1' then redis.call('SET', KEYS[9], ARGV[2]) end
return {'ok', at}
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
    pipe: Any,
    job_id: str,
    h: dict[str, str],
    move: tuple[str, str],
    report: str | None,
    now: float,
) -> None:
    """Keep the tenant's queued/running sets and stored bytes with a status change (``move``:
    from, to) at ``now`` (the store's clock)."""
    old, new = move
    t = h.get("tenant") or "local"
    pipe.zrem(status_index(t, old), job_id)
    pipe.zadd(status_index(t, new), {job_id: float(h["created_at"])})
    if old == "queued":
        pipe.zrem(rkey("tqueued", t), job_id)
    if old == "running":
        pipe.srem(rkey("trunning", t), job_id)
    if new == "queued":
        pipe.zadd(rkey("tqueued", t), {job_id: float(h["created_at"])})
    if new == "running":
        pipe.sadd(rkey("trunning", t), job_id)
        pipe.hset(rkey("turns"), t, repr(now))
    if new == "succeeded" and report_bytes(report):
        pipe.incrby(rkey("tbytes", t), report_bytes(report))


def unindex(pipe: Any, job_id: str, h: dict[str, str]) -> None:
    """Take a deleted job (its hash ``h``) out of every set and map that lists it."""
    pipe.srem(rkey("status", h["status"]), job_id)
    t = h.get("tenant") or "local"
    pipe.zrem(status_index(t, h["status"]), job_id)
    for index in label_indexes(t, h.get("labels")):
        pipe.zrem(index, job_id)
    pipe.zrem(rkey("tjobs", t), job_id)
    pipe.zrem(rkey("tqueued", t), job_id)
    pipe.srem(rkey("trunning", t), job_id)
    if h["status"] == "succeeded" and report_bytes(h.get("report")):
        pipe.decrby(rkey("tbytes", t), report_bytes(h.get("report")))
    if h.get("idem_key"):
        pipe.delete(rkey("idem", h["idem_key"]))
    if h.get("result_key"):
        pipe.srem(rkey("result", h["result_key"]), job_id)
