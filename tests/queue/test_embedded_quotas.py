"""Exact quotas under concurrency (DESIGN §28), embedded back-end: 50 concurrent submits of one
tenant against ``queued_jobs = 5`` accept exactly 5, and 40 concurrent webhook creates stop at
the 32-endpoint cap — the check and the insert are one SQLite transaction.

(The Celery back-end's exactness lives in its Redis script; this drill talks HTTP only, so
adding ``CeleryDeployment`` to ``DEPLOYMENTS`` runs it there too.)"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from service.webhooks.endpoints import MAX_ENDPOINTS
from tests.api.conftest import scene
from tests.queue.deploy import Deployment

pytestmark = pytest.mark.gl

DEPLOYMENTS = [Deployment]


@pytest.fixture(params=DEPLOYMENTS, ids=lambda d: str(d.kind))
def deployed(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Deployment]:
    d = request.param(tmp_path, queue_capacity=200)
    d.start()
    yield d
    d.stop()


def concurrently(
    d: Deployment, n: int, call: Callable[[httpx.Client], httpx.Response]
) -> list[httpx.Response]:
    """``call(client)`` n times at once, each on its own connection."""
    clients = [d.client() for _ in range(n)]
    try:
        with ThreadPoolExecutor(n) as pool:
            return list(pool.map(call, clients))
    finally:
        for c in clients:
            c.close()


def test_50_concurrent_submits_against_5_queued_accept_exactly_5(deployed: Deployment) -> None:
    with deployed.client() as c:
        # running 0: no worker takes a job, so the queue only grows during a burst
        r = c.put("/v1/tenants/local/quota", json={"queued_jobs": 5, "running_jobs": 0})
        assert r.status_code == 200, r.text
        for _ in range(3):  # three bursts: a race shows in one of them (without the fix: 5-12)
            answers = concurrently(deployed, 50, lambda c: c.post("/v1/jobs", json=scene()))
            codes = sorted(a.status_code for a in answers)
            assert codes == [202] * 5 + [429] * 45, codes
            refused = [a for a in answers if a.status_code == 429]
            assert all(a.json()["quota"] == "queued_jobs" for a in refused)
            accepted = sorted(a.json()["id"] for a in answers if a.status_code == 202)
            listed = c.get("/v1/jobs", params={"status": "queued"}).json()["items"]
            assert sorted(j["id"] for j in listed) == accepted
            for job_id in accepted:  # room for the next burst
                assert c.post(f"/v1/jobs/{job_id}/cancel").status_code in (200, 202)


def test_40_concurrent_webhook_creates_stop_at_the_cap(deployed: Deployment) -> None:
    body = {"url": "https://127.0.0.1:9/hook", "events": ["job.failed"]}
    answers = concurrently(deployed, 40, lambda c: c.post("/v1/webhooks", json=body))
    codes = sorted(a.status_code for a in answers)
    assert codes == [201] * MAX_ENDPOINTS + [409] * (40 - MAX_ENDPOINTS), codes
    with deployed.client() as c:
        assert len(c.get("/v1/webhooks").json()["items"]) == MAX_ENDPOINTS
