"""One conformance suite, run against both back-ends (embedded, and Celery on Redis): the
same requests, the same faults, the same answers."""

from __future__ import annotations

import io
import os
import signal
import time
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np
import pytest

from tests.api.conftest import scene
from tests.api.server import wait_for, wait_terminal
from tests.queue.deploy import Deployment
from tests.scenes import LAYERS, full

pytestmark = pytest.mark.gl
Deploy = Callable[..., Deployment]
SLOW = {"X-Texgen-Fault": "slow"}


def submit(c: httpx.Client, doc: dict[str, Any], headers: dict[str, str] | None = None) -> str:
    r = c.post("/v1/jobs", json=doc, headers=headers or {})
    assert r.status_code == 202, r.text
    return str(r.json()["id"])


def frames_done(c: httpx.Client, job_id: str) -> int:
    return int(c.get(f"/v1/jobs/{job_id}").json()["progress"]["frames_done"])


def npz(c: httpx.Client, job_id: str) -> dict[str, bytes]:
    data = np.load(io.BytesIO(c.get(f"/v1/jobs/{job_id}/texcoords.npz").content))
    return {k: data[k].tobytes() for k in data.files}


def test_submit_progress_results(deploy: Deploy) -> None:
    d = deploy()
    with d.client() as c:
        job_id = submit(c, scene(frames={"count": 4, "fps": 8}))
        job = wait_terminal(c, job_id)
        assert job["status"] == "succeeded" and job["attempts"] == 1
        assert job["progress"] == {"frames_done": 4, "frames_total": 4}
        assert job["work"]["frames_rendered"] == 4
        events = c.get(f"/v1/jobs/{job_id}/events").text
        assert events.count("event: progress") == 4 and "event: succeeded" in events
        assert c.get(f"/v1/jobs/{job_id}/frames/3.png").content.startswith(b"\x89PNG")
        assert set(npz(c, job_id)) >= {"positions", "times", "layer0", "layer0_valid"}
        metrics = c.get("/metrics").text
        assert 'texgen_jobs{state="succeeded"}' in metrics and "texgen_queue_depth" in metrics
        wait_for(lambda: 'texgen_workers{state="idle"}' in c.get("/metrics").text)
        ready = c.get("/readyz").json()
        assert ready["ready"] and ready["workers"]


def test_idempotency_and_cancel(deploy: Deploy) -> None:
    d = deploy()
    with d.client() as c:
        a = c.post("/v1/jobs", json=scene(), headers={"Idempotency-Key": "same"})
        b = c.post("/v1/jobs", json=scene(), headers={"Idempotency-Key": "same"})
        assert (a.status_code, b.status_code) == (202, 200)
        assert a.json()["id"] == b.json()["id"]
        running = submit(c, scene(frames={"count": 40, "fps": 8}), SLOW)
        wait_for(lambda: frames_done(c, running) >= 1)
        assert c.post(f"/v1/jobs/{running}/cancel").status_code == 202
        job = wait_terminal(c, running, timeout=20)
        assert job["status"] == "cancelled" and job["progress"]["frames_done"] < 40
        assert c.get(f"/v1/jobs/{running}/frames/0.png").status_code == 409


def test_sigkill_worker_child_mid_job(deploy: Deploy) -> None:
    d = deploy()
    with d.client() as c:
        doc = scene(frames={"count": 8, "fps": 8})
        clean = submit(c, doc)
        victim = submit(c, doc, SLOW)
        pid = d.child_of(c, victim)
        wait_for(lambda: frames_done(c, victim) >= 2)
        os.kill(pid, signal.SIGKILL)
        job = wait_terminal(c, victim, timeout=90)
        assert job["status"] == "succeeded", job
        assert job["attempts"] == 2
        assert wait_terminal(c, clean)["status"] == "succeeded"
        assert npz(c, victim) == npz(c, clean)  # byte-identical coordinates


def test_poison_job_fails_after_three_attempts(deploy: Deploy) -> None:
    d = deploy()
    with d.client() as c:
        poison = submit(c, scene(), {"X-Texgen-Fault": "segfault"})
        others = [submit(c, scene(base_color=[1, 1, 1, i / 10])) for i in range(4)]
        job = wait_terminal(c, poison, timeout=120)
        assert job["status"] == "failed" and job["attempts"] == 3
        assert job["error"]["kind"] == "crashed"
        assert "3 attempts" in job["error"]["message"]
        for o in others:
            assert wait_terminal(c, o, timeout=60)["status"] == "succeeded"


def test_hung_render_is_stopped_at_the_time_limit(deploy: Deploy) -> None:
    d = deploy(time_limit_s=1.5)
    with d.client() as c:
        t0 = time.monotonic()
        job = wait_terminal(c, submit(c, scene(), {"X-Texgen-Fault": "hang"}), timeout=120)
        assert job["status"] == "failed" and job["error"]["kind"] == "timeout"
        assert job["attempts"] == 3 and time.monotonic() - t0 >= 3 * 1.5
        assert wait_terminal(c, submit(c, scene()))["status"] == "succeeded"


def test_api_killed_and_restarted_mid_queue(deploy: Deploy) -> None:
    d = deploy()
    doc = scene(frames={"count": 4, "fps": 8})
    with d.client() as c:
        ids = [submit(c, doc, SLOW) for _ in range(5)]
        wait_for(lambda: frames_done(c, ids[0]) >= 1)
    d.restart_api()
    with d.client() as c:
        jobs = [wait_terminal(c, i, timeout=90) for i in ids]
    assert [j["status"] for j in jobs] == ["succeeded"] * 5
    assert all(1 <= j["attempts"] <= 2 for j in jobs)


def test_cancel_a_hung_job_kills_it_after_the_grace(deploy: Deploy) -> None:
    """A render that never reaches its next frame ignores the cancel flag: after
    TEXGEN_CANCEL_GRACE_S its worker (embedded) or its child (Celery: revoke with terminate)
    is killed, and the job ends cancelled, not retried."""
    d = deploy(cancel_grace_s=1, lease_s=3, time_limit_s=60)
    with d.client() as c:
        job_id = submit(c, scene(), {"X-Texgen-Fault": "hang"})
        wait_for(lambda: frames_done(c, job_id) >= 1)
        assert c.post(f"/v1/jobs/{job_id}/cancel").status_code == 202
        job = wait_terminal(c, job_id, timeout=30)
        assert job["status"] == "cancelled"
        assert job["attempts"] == 1
        assert wait_terminal(c, submit(c, scene()))["status"] == "succeeded"


def test_every_effect_with_every_option_succeeds(deploy: Deploy) -> None:
    """The worker parses exactly what the API validated (the canonical scene): a layer of each
    effect with every optional field given — the explicit texture matrix included — renders."""
    d = deploy()
    with d.client() as c:
        ids = {effect: submit(c, full(effect)) for effect in sorted(LAYERS)}
        for effect, job_id in ids.items():
            job = wait_terminal(c, job_id)
            assert job["status"] == "succeeded", (effect, job["error"])
            assert job["work"]["frames_rendered"] >= 1


def test_identical_scene_is_answered_from_the_cache(deploy: Deploy) -> None:
    """Content-addressed results (DESIGN §11): the same scene again succeeds at once from the
    first job's files (shared, same ETag), unless asked not to; a cancelled job is never a
    source; files go with the last job that refers to them."""
    d = deploy(result_cache=1)
    with d.client() as c:
        doc = scene()
        first = wait_terminal(c, submit(c, doc))
        assert first["status"] == "succeeded" and first["cached_from"] is None
        r = c.post("/v1/jobs", json=doc)
        assert r.status_code == 201, r.text
        hit = r.json()
        assert hit["status"] == "succeeded" and hit["cached_from"] == first["id"]
        assert hit["work"]["frames_rendered"] == 0
        assert r.headers["location"] == f"/v1/jobs/{hit['id']}"
        a = c.get(f"/v1/jobs/{first['id']}/frames/1.png")
        b = c.get(f"/v1/jobs/{hit['id']}/frames/1.png")
        assert a.content == b.content and a.headers["etag"] == b.headers["etag"]
        assert "immutable" in b.headers["cache-control"]
        assert "texgen_cache_hits_total 1.0" in c.get("/metrics").text
        fresh = c.post("/v1/jobs", json=doc, params={"cache": "false"})
        assert fresh.status_code == 202
        again = c.post("/v1/jobs", json=doc, headers={"Cache-Control": "no-cache"})
        assert again.status_code == 202
        assert wait_terminal(c, again.json()["id"])["work"]["frames_rendered"] == 2
        wait_terminal(c, fresh.json()["id"])
        # the source deleted: the hit keeps the files
        assert c.delete(f"/v1/jobs/{first['id']}").status_code == 204
        assert c.get(f"/v1/jobs/{first['id']}").status_code == 404
        assert c.get(f"/v1/jobs/{hit['id']}/frames/1.png").content == a.content
        # every job of this scene deleted: none is a source, the next one renders
        for job_id in (hit["id"], fresh.json()["id"], again.json()["id"]):
            assert c.delete(f"/v1/jobs/{job_id}").status_code == 204
        r = c.post("/v1/jobs", json=doc)
        assert r.status_code == 202 and r.json()["cached_from"] is None
        assert wait_terminal(c, r.json()["id"])["work"]["frames_rendered"] == 2
        # a cancelled job is never a source
        slow = scene(frames={"count": 40, "fps": 8})
        cancelled = submit(c, slow, SLOW)
        c.post(f"/v1/jobs/{cancelled}/cancel")
        assert wait_terminal(c, cancelled)["status"] == "cancelled"
        r = c.post("/v1/jobs", json=slow)
        assert r.status_code == 202 and r.json()["cached_from"] is None
        c.post(f"/v1/jobs/{r.json()['id']}/cancel")


def test_delete_removes_the_job_and_its_files(deploy: Deploy) -> None:
    d = deploy()
    results = d.root / "data" / "results"
    with d.client() as c:
        job_id = submit(c, scene())
        assert wait_terminal(c, job_id)["status"] == "succeeded"
        assert (results / job_id).is_dir()
        assert c.delete(f"/v1/jobs/{job_id}").status_code == 204
        assert not (results / job_id).exists()
        for path in ("", "/events", "/frames/0.png", "/texcoords.npz"):
            assert c.get(f"/v1/jobs/{job_id}{path}").status_code == 404
        assert c.delete(f"/v1/jobs/{job_id}").status_code == 404
        running = submit(c, scene(frames={"count": 40, "fps": 8}), SLOW)
        wait_for(lambda: frames_done(c, running) >= 1)
        assert c.delete(f"/v1/jobs/{running}").status_code == 204
        assert c.get(f"/v1/jobs/{running}").status_code == 404
        time.sleep(1.0)  # the attempt stops at its next frame and publishes nothing
        assert not (results / running).exists()


def test_retention_keeps_shared_files_until_the_last_job(deploy: Deploy) -> None:
    """Retention counts references: the cache source expires first, its files stay for the
    job that shares them, and go with it."""
    d = deploy(result_cache=1, retention_s=4, cleanup_interval_s=0.2)
    results = d.root / "data" / "results"
    with d.client() as c:
        source = submit(c, scene())
        assert wait_terminal(c, source)["status"] == "succeeded"
        time.sleep(2.0)  # the hit expires 2 s after its source: time for the reaper to run
        r = c.post("/v1/jobs", json=scene())
        assert r.status_code == 201 and r.json()["cached_from"] == source
        hit = r.json()["id"]
        assert not (results / hit).exists()  # shared, not copied
        wait_for(lambda: c.get(f"/v1/jobs/{source}").status_code == 404, timeout=20)
        assert (results / source).is_dir()  # the files are the hit's too
        assert c.get(f"/v1/jobs/{hit}/frames/0.png").status_code == 200
        wait_for(lambda: c.get(f"/v1/jobs/{hit}").status_code == 404, timeout=20)
        wait_for(lambda: not (results / source).exists(), timeout=5)
