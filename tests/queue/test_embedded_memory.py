"""Worker memory (DESIGN §28), embedded back-end and Celery: ``TEXGEN_WORKER_MEMORY_MB``
caps a GL worker's resident memory, not its address space — an idle llvmpipe worker maps more than
the cap and renders under it; a job whose worker passes it (the ``balloon`` fault makes
768 MB resident after the first frame) fails after one attempt with kind ``memory``, and the
worker is replaced."""

from __future__ import annotations

from pathlib import Path

import pytest

from service.core.memory import MB, rss_bytes
from tests.api.conftest import scene
from tests.api.server import Server, wait_for, wait_terminal
from tests.queue.test_embedded_faults import submit, worker_of

pytestmark = pytest.mark.gl

CAP_MB = 600


def vm_size(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        line = next(ln for ln in f if ln.startswith("VmSize:"))
    return int(line.split()[1]) * 1024


def test_a_worker_over_its_resident_cap_fails_its_job_once_and_is_replaced(
    tmp_path: Path,
) -> None:
    srv = Server(tmp_path, workers=1, fault_injection=1, result_cache=0, worker_memory_mb=CAP_MB)
    srv.start()
    try:
        with srv.client() as c:
            (idle,) = srv.worker_pids()
            rss = rss_bytes(idle)
            assert rss is not None and rss < CAP_MB * MB
            assert vm_size(idle) > CAP_MB * MB  # an address-space limit would refuse it
            ok = submit(c, scene())
            assert wait_terminal(c, ok)["status"] == "succeeded"  # renders under the cap

            hog = submit(c, scene(frames={"count": 4, "fps": 4}), {"X-Texgen-Fault": "balloon"})
            pid = worker_of(c, hog)
            job = wait_terminal(c, hog, timeout=60)
            assert job["status"] == "failed", job
            assert job["attempts"] == 1  # not retried
            assert job["error"]["kind"] == "memory"
            assert f"memory cap of {CAP_MB} MB" in job["error"]["message"]

            workers = wait_for(lambda: [w for w in c.get("/readyz").json()["workers"]
                                        if w["state"] == "idle"])  # fmt: skip
            assert workers[0]["restarts"] == 1 and workers[0]["pid"] != pid
            after = submit(c, scene())
            assert wait_terminal(c, after)["status"] == "succeeded"
    finally:
        srv.stop()


def test_a_celery_child_over_its_cap_fails_its_job_once(tmp_path: Path) -> None:
    """The same cap on the Celery back-end: the child watches itself (``watch_self``), fails
    its job with kind ``memory`` and ends; the worker's pool starts another child."""
    from tests.queue.conftest import need_redis
    from tests.queue.deploy import CeleryDeployment

    need_redis()
    d = CeleryDeployment(tmp_path, concurrency=1, worker_memory_mb=CAP_MB).start()
    try:
        with d.client() as c:
            wait_for(lambda: c.get("/readyz").status_code == 200, timeout=60)
            hog = submit(c, scene(frames={"count": 4, "fps": 4}), {"X-Texgen-Fault": "balloon"})
            job = wait_terminal(c, hog, timeout=90)
            assert job["status"] == "failed", job
            assert job["attempts"] == 1
            assert job["error"]["kind"] == "memory"
            assert f"memory cap of {CAP_MB} MB" in job["error"]["message"]
            after = submit(c, scene())
            assert wait_terminal(c, after, timeout=90)["status"] == "succeeded"
    finally:
        d.stop()
