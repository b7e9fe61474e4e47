"""Reliability drills of the distributed back-end (DESIGN §28), on a real redis-server and real
``texgen serve --broker`` / ``texgen worker`` processes: exact quotas under concurrent
requests, one clock (Redis ``TIME``) however wrong a host's is, and Redis killed under submit
load. Each is a row of the README's reliability table."""

from __future__ import annotations

import time
from datetime import datetime
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest
import redis

from tests.api.conftest import scene
from tests.api.server import wait_terminal
from tests.queue.conftest import need_redis
from tests.queue.deploy import CeleryDeployment
from tests.queue.test_conformance import SLOW

HOOK = "https://127.0.0.1:9/hook"  # never called: the endpoints are only counted


@pytest.fixture(autouse=True)
def _redis_present() -> None:
    need_redis()


def test_exact_quotas_under_concurrent_requests(tmp_path: Path) -> None:
    """50 concurrent submits of one tenant against ``queued_jobs = 5`` make exactly 5 jobs
    (the check and the insert are one Lua script), and 40 concurrent webhook creates make
    exactly 32 endpoints, the cap. No worker runs, so the queued jobs stay queued."""
    d = CeleryDeployment(tmp_path, quota_queued_jobs=5, rate_per_s=1000, rate_burst=2000)
    d.start_without_workers()
    try:
        with ThreadPoolExecutor(50) as pool, d.client() as c:
            docs = [scene(base_color=[1, 1, 1, k / 50]) for k in range(50)]
            codes = Counter(pool.map(lambda doc: c.post("/v1/jobs", json=doc).status_code, docs))
            assert codes == {202: 5, 429: 45}, codes
            assert c.get("/v1/quota").json()["usage"]["queued_jobs"] == 5
            assert len(c.get("/v1/jobs", params={"status": "queued"}).json()["items"]) == 5
            body = {"url": HOOK, "events": ["job.failed"]}
            made = Counter(
                pool.map(lambda _: c.post("/v1/webhooks", json=body).status_code, range(40))
            )
            assert made == {201: 32, 409: 8}, made
            assert len(c.get("/v1/webhooks").json()["items"]) == 32
    finally:
        d.stop()


def redis_now(port: int) -> float:
    seconds, micros = redis.Redis(port=port).time()
    return float(seconds) + micros / 1e6


def test_one_clock_redis_time_not_the_hosts(tmp_path: Path) -> None:
    """The API's host clock runs 40 s ahead and the worker's 40 s behind (``time.time`` of
    each process, skewed by tests/queue/skewed_clock): a job's times are Redis ``TIME``'s,
    and the API's reaper (lease 5 s) does not take a live job's heartbeat — written by a host
    80 s behind it — for a dead one: one attempt, not a job requeued every second."""
    skewed = str(Path(__file__).parent / "skewed_clock")
    d = CeleryDeployment(tmp_path, workers=1, concurrency=1, lease_s=5, time_limit_s=60)
    d.api_env = {"PYTHONPATH": skewed, "TEXGEN_TEST_CLOCK_SKEW_S": "40"}
    d.worker_env = {"PYTHONPATH": skewed, "TEXGEN_TEST_CLOCK_SKEW_S": "-40"}
    d.start()
    try:
        with d.client() as c:
            before = redis_now(d.redis.port)
            job_id = c.post("/v1/jobs", json=scene(frames={"count": 12, "fps": 8}), headers=SLOW)
            assert job_id.status_code == 202, job_id.text
            job = wait_terminal(c, job_id.json()["id"], timeout=90)
            after = redis_now(d.redis.port)
            events = c.get(f"/v1/jobs/{job['id']}/events").text
        assert job["status"] == "succeeded" and job["attempts"] == 1, job
        assert "heartbeats" not in events and events.count("event: queued") == 1, events
        stamps = [job[k] for k in ("created_at", "started_at", "finished_at")]
        times = [datetime.fromisoformat(s).timestamp() for s in stamps]
        assert before - 1 <= times[0] <= times[1] <= times[2] <= after + 1, (before, times, after)
        lease = redis.Redis(port=d.redis.port, decode_responses=True)
        deadline = float(lease.hget(f"texgen:job:{job['id']}", "deadline") or 0)
        assert abs(deadline - (times[1] + 65)) < 5  # Redis TIME + the hard limit
    finally:
        d.stop()
