"""Reliability drills of the distributed back-end (DESIGN §28), on a real redis-server and real
``texgen serve --broker`` / ``texgen worker`` processes: exact quotas under concurrent
requests, one clock (Redis ``TIME``) however wrong a host's is, and Redis killed under submit
load. Each is a row of the README's reliability table."""

from __future__ import annotations

import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

import httpx
import pytest
import redis

from schemas.jobs import JobStatus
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


@pytest.mark.gl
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


TINY = {"width": 8, "height": 8, "formats": ["png"], "texcoords": "npz"}


class Submitter:
    """Submits job ``k`` at ``start + k × every`` with Idempotency-Key ``k<k>``, again after
    each 503 (whose ``Retry-After`` it checks) until it is taken; counts every answer."""

    def __init__(self, c: httpx.Client, every: float) -> None:
        self.c, self.every, self.start = c, every, time.monotonic()
        self.codes: Counter[int] = Counter()
        self.ids: dict[int, str] = {}
        self.wrong: list[str] = []

    def doc(self, k: int) -> dict[str, object]:
        return scene(base_color=[1, 1, 1, k / 100], frames={"times": [0.0]}, output=TINY)

    def post(self, k: int) -> httpx.Response:
        return self.c.post("/v1/jobs", json=self.doc(k), headers={"Idempotency-Key": f"k{k}"})

    def __call__(self, k: int) -> None:
        time.sleep(max(0.0, self.start + k * self.every - time.monotonic()))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                r = self.post(k)
            except httpx.TransportError as exc:  # the API must answer, Redis or not
                self.wrong.append(f"job {k}: {exc!r}")
                return
            self.codes[r.status_code] += 1
            if r.status_code in (200, 202):
                self.ids[k] = r.json()["id"]
                return
            if r.status_code != 503 or not r.headers.get("retry-after"):
                self.wrong.append(f"{r.status_code} {r.headers} {r.text[:300]}")
                return
            time.sleep(0.2)
        self.wrong.append(f"job {k} not taken in 60 s")


@pytest.mark.gl
def test_redis_killed_under_submit_load(tmp_path: Path) -> None:
    """30 submits over 6 s while Redis is SIGKILLed twice (down 1 s, then 3 s) and restarted
    from its AOF (``appendfsync always``): the API answers 503 with Retry-After meanwhile,
    never a 500; every job that got a 202 is found and succeeds within the time limit + 60 s;
    the worker lives through both (the same process); and each submit retried with its
    Idempotency-Key after the outage gets its own job (the key never names a job that was
    not written)."""
    limit = 30
    d = CeleryDeployment(tmp_path, workers=1, concurrency=2, time_limit_s=limit).start()
    worker = d.workers[0]
    try:
        with d.client() as c, ThreadPoolExecutor(8) as pool:
            sub = Submitter(c, every=0.2)
            done = list(map(pool.submit, [sub] * 30, range(30)))
            down = []
            for at, outage in ((1.0, 1.0), (2.5, 3.0)):
                time.sleep(max(0.0, sub.start + at - time.monotonic()))
                d.redis.stop(hard=True)  # SIGKILL
                time.sleep(0.5)
                down.append(c.get("/v1/jobs"))
                time.sleep(outage - 0.5)
                d.redis.start()
            for f in done:
                f.result()
            assert sub.wrong == [], sub.wrong
            assert [r.status_code for r in down] == [503, 503]
            assert all(r.headers["retry-after"] for r in down)
            assert sub.codes[503] >= 1 and set(sub.codes) <= {200, 202, 503}, sub.codes
            assert sorted(sub.ids) == list(range(30))
            t0 = time.monotonic()
            jobs = [wait_terminal(c, i, timeout=limit + 60) for i in sub.ids.values()]
            assert [j["status"] for j in jobs] == ["succeeded"] * 30, [
                (j["status"], j["error"]) for j in jobs
            ]
            assert time.monotonic() - t0 <= limit + 60
            for k, job_id in sub.ids.items():  # the client's retry after the outage
                again = sub.post(k)
                assert again.status_code == 200 and again.json()["id"] == job_id, again.text
        assert worker.proc is not None and worker.proc.poll() is None  # it reconnected
    finally:
        d.stop()


def test_an_idempotency_key_never_blocks_its_retry(tmp_path: Path) -> None:
    """A key bound to a job that was never written (what a Redis killed between the old
    SET NX claim and the job's write left behind) is free: the retry makes its job, 202, and
    the next retry gets that job, 200; a different scene under the same key is still a 422."""
    d = CeleryDeployment(tmp_path).start_without_workers()
    try:
        r = redis.Redis(port=d.redis.port, decode_responses=True)
        r.set("texgen:idem:local:lost", "never-written")
        with d.client() as c:
            key = {"Idempotency-Key": "lost"}
            first = c.post("/v1/jobs", json=scene(), headers=key)
            assert first.status_code == 202, first.text
            again = c.post("/v1/jobs", json=scene(), headers=key)
            assert again.status_code == 200 and again.json()["id"] == first.json()["id"]
            other = c.post("/v1/jobs", json=scene(base_color=[1, 0, 0, 1]), headers=key)
            assert other.status_code == 422
        assert r.get("texgen:idem:local:lost") == first.json()["id"]
    finally:
        d.stop()


@pytest.mark.gl
def test_many_tenants_nothing_lost_and_a_lone_job_goes_first(tmp_path: Path) -> None:
    """The load drill scaled down (bench/tenant_load.py runs it at 100 × 50): 10 tenants ×
    10 tiny jobs, interleaved, on Celery with 2 workers, then a tenant with one job: every job
    succeeds, and the lone job waits for at most one job of each tenant (fair share) and the
    two running ones — not for the whole backlog ahead of it, as first come, first served
    would make it."""
    from testing.tenant_load import Tenants, interleaved, lost, stamp, started_between

    d = CeleryDeployment(
        tmp_path, workers=2, concurrency=1, auth="keys", rate_per_s=1000, rate_burst=2000
    ).start()
    try:
        names = [f"t{k}" for k in range(10)]
        load = Tenants(d.api.url, d.key("ops", "admin"))
        load.make([*names, "solo"])
        made = load.submit(interleaved(names, 10))
        (solo,) = load.submit(["solo"])
        jobs = load.read([*made, solo], timeout=150)
        assert lost(jobs) == []
        lone = jobs[-1]
        start, end = stamp(lone["created_at"]), stamp(lone["started_at"])
        assert start is not None and end is not None
        ahead = [j for j in jobs[:-1] if (stamp(j["started_at"]) or 0) > start]
        assert len(ahead) >= 2 * len(names)  # a backlog was there to jump (62 when measured)
        assert started_between(jobs[:-1], start, end) <= len(names) + 2
    finally:
        d.stop()


def test_a_pick_claimed_by_another_worker_is_left_alone(tmp_path: Path) -> None:
    """Fault isolation in the ticket loop (the cause of a sweep cell failed "the worker
    died" right after a sibling's crash, with max_attempts 1): a fair-share pick that another
    worker claimed between the pick and its read is running, on its last attempt — it is that
    worker's, and this ticket neither fails nor cancels it. A pick still queued with every
    attempt used (requeued by the reaper) is failed, as before."""
    from service.backend.distributed.tasks import _used_up
    from service.core.settings import Settings
    from tests.queue.conftest import job_store

    with job_store("redis", tmp_path) as store:
        settings = Settings(max_attempts=1, broker=store.url)
        row, _ = store.create(
            kind="job", scene="{}", body_hash="b", frames_total=1, formats=["png"],
            texcoords="none",
        )  # fmt: skip
        assert store.next_fair() == row.id  # this ticket's pick ...
        other = store.claim(row.id, "w:1", store.now() + 60, task="t.1", queued_only=True)
        assert other is not None and other.attempts == 1  # ... claimed by another ticket
        assert _used_up(store, settings, store.get(row.id), picked=True)  # pick again
        store.request_cancel(row.id)
        store.requeue(row.id, "its worker stopped sending heartbeats")
        store.claim(row.id, "w:2", store.now() + 60, task="t.2", queued_only=True)
        assert not store.finish(row.id, JobStatus.cancelled, only_queued=True)
        job = store.get(row.id)
        assert job.status == JobStatus.running and job.error is None, job
        store.requeue(row.id, "its worker stopped sending heartbeats")  # attempts 2 ≥ 1
        assert _used_up(store, settings, store.get(row.id), picked=True)
        assert store.get(row.id).status == JobStatus.failed
