"""Tenants on both back-ends (DESIGN §18): fair share as a property; and, distributed, one
rate budget and at-once revocation however many API processes run, secrets nowhere in
Redis."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import redis

from tests.api.conftest import scene
from tests.api.server import wait_terminal
from tests.keys import bearer
from tests.queue.conftest import need_redis
from tests.queue.deploy import CeleryDeployment
from tests.queue.test_conformance import SLOW, Deploy, submit

RW = ("jobs:read", "jobs:write")


@pytest.mark.gl
def test_fair_share(deploy: Deploy) -> None:
    """Tenant a queues 40 jobs, then b queues 1: b's job starts before any of a's jobs after
    the first workers + 1 (two worker processes on each back-end)."""
    d = deploy(auth="keys", rate_per_s=1000, rate_burst=2000)
    workers = 2
    ka, kb = d.key("a", *RW), d.key("b", *RW)
    doc = scene(frames={"count": 16, "fps": 8}, output={"width": 16, "height": 16})
    with d.client(ka) as a, d.client(kb) as b:
        mine = [submit(a, doc, SLOW) for _ in range(40)]  # 16 × 0.25 s each
        theirs = submit(b, doc, SLOW)
        job = wait_terminal(b, theirs, timeout=120)
        assert job["status"] == "succeeded"
        later = [a.get(f"/v1/jobs/{i}").json() for i in mine[workers + 1 :]]
        early = [j["id"] for j in later if j["started_at"] and j["started_at"] < job["started_at"]]
        assert early == [], f"a's jobs started before b's: {early}"
        started = [j for j in (a.get(f"/v1/jobs/{i}").json() for i in mine) if j["started_at"]]
        assert len(started) >= workers  # a was running all along
        for i in mine:
            assert a.delete(f"/v1/jobs/{i}").status_code == 204


def redis_text(port: int) -> str:
    """Every key and value in the Redis at ``port``, as text."""
    r: Any = redis.Redis(port=port, decode_responses=True)
    read = {
        "string": r.get,
        "hash": r.hgetall,
        "list": lambda k: r.lrange(k, 0, -1),
        "set": r.smembers,
        "zset": lambda k: r.zrange(k, 0, -1, withscores=True),
        "stream": r.xrange,
    }
    return "\n".join(f"{k} {read[r.type(k)](k)}" for k in r.scan_iter(count=1000))


def test_one_rate_budget_and_revocation_across_api_processes(tmp_path: Path) -> None:
    """Two API processes on one Redis: a key's burst of 10 is 10 answers in all, not per
    process; a revoked key stops on both at once; no secret is stored in Redis."""
    need_redis()
    d = CeleryDeployment(tmp_path, auth="keys", rate_per_s=0.1, rate_burst=10)
    d.start_without_workers()
    try:
        other = d.second_api()
        key, spare = d.key("r", *RW), d.key("r", *RW)
        apis = [d.client(key), other.client(headers=bearer(key))]
        codes = [apis[k % 2].get("/v1/quota").status_code for k in range(30)]
        assert codes.count(200) == 10 and codes.count(429) == 20, codes
        r = apis[1].get("/v1/quota")
        assert r.status_code == 429 and r.headers["ratelimit-policy"] == '"burst";q=10;w=100'
        for c in apis:
            c.close()
        both = [d.client(spare), other.client(headers=bearer(spare))]
        assert [c.get("/v1/jobs").status_code for c in both] == [200, 200]
        spare_id = spare.split("_")[1]
        cmd = [sys.executable, "-m", "service.cli", "keys", "revoke", *d.store_args(), spare_id]
        subprocess.run(cmd, check=True, capture_output=True, timeout=60)
        assert [c.get("/v1/jobs").status_code for c in both] == [401, 401]
        for c in both:
            c.close()
        stored = redis_text(d.redis.port)
        assert spare_id in stored
        for k in (key, spare):
            assert k.split("_", 2)[2] not in stored
    finally:
        d.stop()


@pytest.mark.gl
def test_jobs_held_by_a_quota_run_once_it_is_raised(deploy: Deploy) -> None:
    """A tenant whose running-jobs quota is 0 queues jobs that no worker takes; raised, they
    run — on Celery too, where the tickets were spent while the quota held them back."""
    d = deploy(auth="keys", rate_per_s=1000, rate_burst=2000)
    key, admin = d.key("held", *RW), d.key("ops", "admin")
    with d.client(key) as c, d.client(admin) as a:
        assert a.put("/v1/tenants/held/quota", json={"running_jobs": 0}).status_code == 200
        ids = [submit(c, scene(base_color=[1, 1, 1, k / 4])) for k in range(2)]
        time.sleep(3.0)
        assert [c.get(f"/v1/jobs/{i}").json()["status"] for i in ids] == ["queued"] * 2
        assert a.put("/v1/tenants/held/quota", json={"running_jobs": 1}).status_code == 200
        done = [wait_terminal(c, i, timeout=60) for i in ids]
        assert [j["status"] for j in done] == ["succeeded"] * 2
        spans = sorted((j["started_at"], j["finished_at"]) for j in done)
        assert spans[0][1] <= spans[1][0]  # one at a time, as the quota says
