"""Faults only the distributed back-end has: a whole worker killed (the broker's visibility
timeout brings the job back), a duplicate run, Redis restarted with AOF, and a chaos loop of
random kills. Real redis-server, real ``celery worker`` subprocesses."""

from __future__ import annotations

import os
import random
import signal
import time
from pathlib import Path

import pytest

from tests.api.conftest import scene, static_scene
from tests.api.server import alive, wait_for, wait_terminal
from tests.queue.conftest import need_redis
from tests.queue.deploy import CeleryDeployment
from tests.queue.test_conformance import SLOW, frames_done, npz, submit

pytestmark = pytest.mark.gl


@pytest.fixture(autouse=True)
def _redis_present() -> None:
    need_redis()


def test_whole_worker_killed_job_returns_after_visibility_timeout(tmp_path: Path) -> None:
    # hard limit 4 + 5 s; visibility just above it; no heartbeat reaping in the way. The
    # limit leaves room for a fresh worker's first job (its GL context, compiling) beside the
    # 1.5 s the slow fault sleeps: at 2 s a loaded 2-core machine ran over it
    d = CeleryDeployment(tmp_path, time_limit_s=4, visibility_timeout_s=10, lease_s=600).start()
    try:
        with d.client() as c:
            job_id = submit(c, scene(frames={"count": 6, "fps": 8}), SLOW)
            wait_for(lambda: frames_done(c, job_id) >= 1)
            t_kill = time.monotonic()
            d.workers[0].kill()  # main process and its children, SIGKILL
            d.add_worker()
            job = wait_terminal(c, job_id, timeout=90)
            assert job["status"] == "succeeded" and job["attempts"] == 2
            assert time.monotonic() - t_kill >= 9  # it waited for the visibility timeout
    finally:
        d.stop()


def test_duplicate_run_after_the_visibility_timeout_is_harmless(tmp_path: Path) -> None:
    """A worker frozen (SIGSTOP) past the visibility timeout: the broker redelivers the job
    to a second worker; then the first wakes up and finishes too. One result, the first
    finish wins, the coordinates are the same either way."""
    d = CeleryDeployment(
        tmp_path, workers=1, concurrency=1, time_limit_s=30, visibility_timeout_s=3, lease_s=600
    ).start()
    try:
        with d.client() as c:
            doc = static_scene(frames={"count": 6, "fps": 8})
            clean = wait_terminal(c, submit(c, doc))
            job_id = submit(c, doc, SLOW)
            wait_for(lambda: frames_done(c, job_id) >= 1)
            frozen = d.workers[0]
            assert frozen.proc is not None
            os.killpg(frozen.proc.pid, signal.SIGSTOP)
            d.add_worker()
            job = wait_terminal(c, job_id, timeout=90)
            os.killpg(frozen.proc.pid, signal.SIGCONT)
            assert job["status"] == "succeeded" and job["attempts"] == 2
            assert job["work"]["frames_reshaded"] == 6  # the default path, two layers
            time.sleep(3)  # the thawed first run finishes or fails against a terminal job
            again = c.get(f"/v1/jobs/{job_id}").json()
            assert again["status"] == "succeeded" and again["finished_at"] == job["finished_at"]
            assert npz(c, job_id) == npz(c, clean["id"])
    finally:
        d.stop()


def test_redis_restart_with_aof_keeps_queued_jobs(tmp_path: Path) -> None:
    d = CeleryDeployment(tmp_path, workers=0).start_without_workers()
    try:
        with d.client() as c:
            ids = [submit(c, scene(base_color=[1, 1, 1, 0.5 + i / 20])) for i in range(4)]
        d.redis.stop()  # SIGTERM: AOF is fsynced on every write
        with d.client() as c:  # meanwhile: 503 with Retry-After, never a 500
            down = c.post("/v1/jobs", json=scene())
            assert down.status_code == 503 and down.headers["retry-after"]
            assert c.get(f"/v1/jobs/{ids[0]}").status_code == 503
        d.redis.start()
        d.add_worker()
        with d.client() as c:
            jobs = [wait_terminal(c, i, timeout=90) for i in ids]
        assert [j["status"] for j in jobs] == ["succeeded"] * 4
    finally:
        d.stop()


def test_chaos_every_job_ends_terminal_none_lost(tmp_path: Path) -> None:
    """30 jobs while worker children and whole workers are killed at random: every job ends
    succeeded or failed (never lost, never stuck), attempts never above the maximum."""
    rng = random.Random(7)
    d = CeleryDeployment(
        tmp_path, workers=2, concurrency=2, time_limit_s=20, visibility_timeout_s=26, lease_s=6
    ).start()
    try:
        with d.client() as c:
            ids = [
                submit(c, scene(frames={"count": 4, "fps": 8}, base_color=[1, 1, 1, i / 40]), SLOW)
                for i in range(30)
            ]
            deadline = time.monotonic() + 40
            kills = 0
            while time.monotonic() < deadline:
                time.sleep(rng.uniform(0.4, 1.2))
                states = {i: c.get(f"/v1/jobs/{i}").json()["status"] for i in ids}
                if all(s in ("succeeded", "failed", "cancelled") for s in states.values()):
                    break
                running = [i for i, s in states.items() if s == "running"]
                if not running:
                    continue
                if rng.random() < 0.7:
                    try:
                        pid = d.child_of(c, rng.choice(running), timeout=2.0)
                        if alive(pid):
                            os.kill(pid, signal.SIGKILL)
                            kills += 1
                    except (AssertionError, ProcessLookupError):
                        pass
                else:
                    live = [w for w in d.workers if w.proc and w.proc.poll() is None]
                    rng.choice(live).kill()
                    d.add_worker()
                    kills += 1
            jobs = [wait_terminal(c, i, timeout=180) for i in ids]
        assert kills >= 3, kills
        ended = ("succeeded", "failed")
        assert all(j["status"] in ended for j in jobs), [
            (j["status"], j["attempts"], j["error"]) for j in jobs if j["status"] not in ended
        ]
        assert all(1 <= j["attempts"] <= 3 for j in jobs)
        assert sum(j["status"] == "succeeded" for j in jobs) >= 20
    finally:
        d.stop()
