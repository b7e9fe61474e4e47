"""Faults against the embedded back-end: real worker processes killed, real API restarts.

Each test runs its own ``texgen serve`` subprocess (own port and data directory) with fault
injection on: ``X-Texgen-Fault`` makes a worker slow (0.25 s a frame), crash (SIGKILL itself),
segfault or hang after its first frame, on every attempt.
"""

from __future__ import annotations

import io
import os
import signal
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.api.conftest import scene, static_scene
from tests.api.server import Server, alive, wait_for, wait_terminal

pytestmark = pytest.mark.gl

SLOW = {"X-Texgen-Fault": "slow"}


def submit(c: httpx.Client, doc: dict, headers: dict | None = None) -> str:  # type: ignore[type-arg]
    r = c.post("/v1/jobs", json=doc, headers=headers or {})
    assert r.status_code == 202, r.text
    return str(r.json()["id"])


def worker_of(c: httpx.Client, job_id: str) -> int:
    def find() -> int | None:
        for w in c.get("/readyz").json()["workers"]:
            if w["job"] == job_id and w["pid"]:
                return int(w["pid"])
        return None

    pid: int = wait_for(find)
    return pid


def frames_done(c: httpx.Client, job_id: str) -> int:
    return int(c.get(f"/v1/jobs/{job_id}").json()["progress"]["frames_done"])


def npz(c: httpx.Client, job_id: str) -> dict[str, bytes]:
    data = np.load(io.BytesIO(c.get(f"/v1/jobs/{job_id}/texcoords.npz").content))
    return {k: data[k].tobytes() for k in data.files}


def test_sigkill_worker_mid_job_retries_with_identical_coordinates(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=2, fault_injection=1, result_cache=0).start()
    try:
        with srv.client() as c:
            doc = static_scene(frames={"count": 8, "fps": 8})
            clean = submit(c, doc)
            victim = submit(c, doc, SLOW)
            pid = worker_of(c, victim)
            wait_for(lambda: frames_done(c, victim) >= 2)
            os.kill(pid, signal.SIGKILL)
            job = wait_terminal(c, victim)
            assert job["status"] == "succeeded", job
            assert job["attempts"] == 2
            assert job["work"]["frames_reshaded"] == 8  # the default path, two layers
            assert job["work"]["coherence_fallback"] is None
            assert wait_terminal(c, clean)["status"] == "succeeded"
            assert npz(c, victim) == npz(c, clean)  # byte-identical coordinates
            workers = c.get("/readyz").json()["workers"]
            assert sum(w["restarts"] for w in workers) == 1
            assert pid not in [w["pid"] for w in workers]
            assert "texgen_worker_restarts_total 1.0" in c.get("/metrics").text
    finally:
        srv.stop()


def test_poison_job_fails_after_three_attempts_others_complete(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=2, fault_injection=1, result_cache=0).start()
    try:
        with srv.client() as c:
            poison = submit(c, scene(), {"X-Texgen-Fault": "segfault"})
            others = [submit(c, scene(base_color=[1, 1, 1, i / 10])) for i in range(6)]
            crash = submit(c, scene(), {"X-Texgen-Fault": "crash"})
            job = wait_terminal(c, poison, timeout=90)
            assert job["status"] == "failed"
            assert job["attempts"] == 3
            assert job["error"]["kind"] == "crashed"
            assert "SIGSEGV" in job["error"]["message"]
            assert "3 attempts" in job["error"]["message"]
            job = wait_terminal(c, crash, timeout=90)
            assert job["status"] == "failed" and "SIGKILL" in job["error"]["message"]
            for o in others:
                assert wait_terminal(c, o)["status"] == "succeeded"
            wait_for(lambda: c.get("/readyz").json()["ready"])
    finally:
        srv.stop()


def test_hung_render_is_killed_at_the_time_limit(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=1, fault_injection=1, result_cache=0, time_limit_s=1.5).start()
    try:
        with srv.client() as c:
            t0 = time.monotonic()
            hung = submit(c, scene(), {"X-Texgen-Fault": "hang"})
            job = wait_terminal(c, hung, timeout=60)
            assert job["status"] == "failed"
            assert job["error"]["kind"] == "timeout"
            assert "time limit of 1.5 s" in job["error"]["message"]
            assert job["attempts"] == 3
            assert time.monotonic() - t0 >= 3 * 1.5
            ok = submit(c, scene())  # the pool recovered
            assert wait_terminal(c, ok)["status"] == "succeeded"
    finally:
        srv.stop()


def test_api_killed_and_restarted_mid_queue_loses_nothing(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=1, fault_injection=1, result_cache=0).start()
    doc = scene(frames={"count": 4, "fps": 8})
    with srv.client() as c:
        ids = [submit(c, doc, SLOW) for _ in range(5)]
        pid = worker_of(c, ids[0])
        wait_for(lambda: frames_done(c, ids[0]) >= 1)
    srv.kill()
    wait_for(lambda: not alive(pid), timeout=5)  # workers never outlive the API
    srv.start()
    try:
        with srv.client() as c:
            jobs = [wait_terminal(c, i, timeout=60) for i in ids]
            assert [j["status"] for j in jobs] == ["succeeded"] * 5
            assert jobs[0]["attempts"] == 2  # it was running when the API died
            assert all(j["attempts"] == 1 for j in jobs[1:])
            events = c.get(f"/v1/jobs/{ids[0]}/events")
            assert "the service restarted while the job was running" in events.text
    finally:
        srv.stop()


def test_sigterm_drains_running_job_then_resumes_queue(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=1, fault_injection=1, result_cache=0, drain_grace_s=10).start()
    doc = scene(frames={"count": 6, "fps": 8})
    with srv.client() as c:
        running = submit(c, doc, SLOW)
        queued = submit(c, doc, SLOW)
        worker_of(c, running)
        pids = srv.worker_pids()
    # uvicorn re-raises SIGTERM after its graceful shutdown: the exit status says SIGTERM
    assert srv.stop() in (0, -signal.SIGTERM)
    assert '"msg": "service stopped"' in srv.log.read_text()
    assert not any(alive(p) for p in pids)
    srv.start()
    try:
        with srv.client() as c:
            first = c.get(f"/v1/jobs/{running}").json()
            assert first["status"] == "succeeded" and first["attempts"] == 1  # finished in grace
            second = wait_terminal(c, queued)
            assert second["status"] == "succeeded" and second["attempts"] == 1
    finally:
        srv.stop()


def test_sigterm_grace_over_requeues_without_charging_an_attempt(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=1, fault_injection=1, result_cache=0, drain_grace_s=0.5).start()
    with srv.client() as c:
        job_id = submit(c, scene(frames={"count": 20, "fps": 8}), SLOW)
        wait_for(lambda: frames_done(c, job_id) >= 1)
    srv.stop()
    srv.start()
    try:
        with srv.client() as c:
            job = wait_terminal(c, job_id, timeout=60)
            assert job["status"] == "succeeded" and job["attempts"] == 1
    finally:
        srv.stop()


def test_full_queue_is_429_with_retry_after(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=1, fault_injection=1, result_cache=0, queue_capacity=2).start()
    try:
        with srv.client() as c:
            doc = scene(frames={"count": 8, "fps": 8})
            statuses = [c.post("/v1/jobs", json=doc, headers=SLOW) for _ in range(5)]
            codes = [r.status_code for r in statuses]
            assert 429 in codes and codes.count(202) >= 2
            full = statuses[codes.index(429)]
            assert full.headers["content-type"] == "application/problem+json"
            assert int(full.headers["retry-after"]) >= 1
            for r in statuses:
                if r.status_code == 202:
                    c.post(f"/v1/jobs/{r.json()['id']}/cancel")
    finally:
        srv.stop()


def test_results_expire_after_retention(tmp_path: Path) -> None:
    srv = Server(tmp_path, workers=1, result_cache=0, retention_s=1, cleanup_interval_s=0.2).start()
    try:
        with srv.client() as c:
            job_id = submit(c, scene())
            assert wait_terminal(c, job_id)["status"] == "succeeded"
            assert (tmp_path / "results" / job_id).is_dir()
            wait_for(lambda: c.get(f"/v1/jobs/{job_id}").status_code == 404, timeout=10)
            assert not (tmp_path / "results" / job_id).exists()
    finally:
        srv.stop()


def test_no_worker_ready_is_503(tmp_path: Path) -> None:
    os.environ["TEXGEN_DEVICE_INDEX"] = "7"  # no such EGL device: workers cannot start
    try:
        srv = Server(tmp_path, workers=1).start(wait_ready=False)
    finally:
        del os.environ["TEXGEN_DEVICE_INDEX"]
    try:
        with srv.client() as c:
            wait_for(lambda: c.get("/readyz").json()["workers"][0]["error"])
            r = c.get("/readyz")
            assert r.status_code == 503
            assert "device" in r.json()["workers"][0]["error"]
            r = c.post("/v1/render", json=scene())
            assert r.status_code == 503
            assert r.headers["content-type"] == "application/problem+json"
    finally:
        srv.stop()


def test_api_killed_10_times_under_submit_load_loses_no_job(tmp_path: Path) -> None:
    """DESIGN §28: SIGKILL the API 10 times while clients submit; after each restart the
    SQLite file passes ``integrity_check``, and every job that got a 202 is there exactly once
    and reaches a final state."""
    import functools
    import sqlite3
    import threading

    srv = Server(tmp_path, workers=1, result_cache=0).start()
    accepted: list[str] = []  # the ids of every 202
    stop, go = threading.Event(), threading.Event()
    cheap = {"width": 32, "height": 32, "formats": ["png"], "texcoords": "none"}

    def load() -> None:
        while not stop.is_set():
            go.wait(1)
            try:
                with httpx.Client(base_url=srv.url, timeout=5) as c:
                    r = c.post("/v1/jobs", json=scene(output=cheap))
                if r.status_code == 202:
                    accepted.append(r.json()["id"])
            except httpx.TransportError:  # the API is down: the client would retry
                time.sleep(0.05)

    def grew(before: int) -> bool:
        return len(accepted) > before

    submitters = [threading.Thread(target=load, daemon=True) for _ in range(3)]
    for t in submitters:
        t.start()
    try:
        for _ in range(10):
            go.set()
            wait_for(functools.partial(grew, len(accepted) + 2), timeout=30)
            srv.kill()  # with submits in flight
            go.clear()
            db = sqlite3.connect(tmp_path / "jobs.sqlite")
            assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
            db.close()
            srv.start(wait_ready=False)
        stop.set()
        for t in submitters:
            t.join(10)
        with srv.client() as c:
            jobs = [wait_terminal(c, i, timeout=120) for i in accepted]
            assert {j["status"] for j in jobs} == {"succeeded"}
            listed: list[str] = []
            cursor = None
            while True:
                page = c.get(
                    "/v1/jobs", params={"limit": 100, **({"cursor": cursor} if cursor else {})}
                )
                listed += [j["id"] for j in page.json()["items"]]
                cursor = page.json().get("next_cursor")
                if not cursor:
                    break
        assert len(accepted) == len(set(accepted)) >= 10
        assert sorted(set(listed) & set(accepted)) == sorted(accepted)
        assert len(listed) == len(set(listed))  # each job once
    finally:
        stop.set()
        srv.stop()
