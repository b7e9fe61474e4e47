"""Many tenants against one deployment, shared by the load drill's test
(tests/queue/test_redis_drills.py, 10 × 10) and its benchmark (bench/tenant_load.py,
100 × 50 and a 1,000-job backlog): keys made over HTTP with an admin key, tiny scenes
submitted in an interleaved order from a thread pool, then every job read back by its own
tenant. Nothing here knows the back-end."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx

RW = ["jobs:read", "jobs:write"]
FINAL = ("succeeded", "failed", "cancelled")


def tiny(i: int) -> dict[str, Any]:
    """An 8² one-frame job of a cube in its base colour; ``i`` makes each scene different (no
    cache hit, no replay)."""
    return {
        "mesh": {"builtin": "cube"},
        "base_color": [1.0, 1.0, i / 1e6, 1.0],
        "frames": {"times": [0.0]},
        "output": {"width": 8, "height": 8, "formats": ["png"], "texcoords": "none"},
    }


def stamp(iso: str | None) -> float | None:
    return datetime.fromisoformat(iso).timestamp() if iso else None


@dataclass
class Tenants:
    """Clients of ``url``, one per tenant, with keys the admin key made."""

    url: str
    admin: str
    keys: dict[str, str] = field(default_factory=dict)

    def auth(self, tenant: str) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.keys[tenant]}"}

    def make(self, names: Iterable[str]) -> None:
        with httpx.Client(base_url=self.url, timeout=60) as c:
            for t in names:
                r = c.post(
                    "/v1/keys",
                    json={"tenant": t, "scopes": RW},
                    headers={"Authorization": f"Bearer {self.admin}"},
                )
                r.raise_for_status()
                self.keys[t] = r.json()["key"]

    def submit(self, order: list[str], threads: int = 8) -> list[tuple[str, str]]:
        """Submit one tiny job per entry of ``order`` (a tenant's name); returns (tenant,
        job id) of each, in order. Any answer but 202 raises. One client (one keep-alive
        connection) per thread, each request with its tenant's key: a connection per tenant
        would sit idle past the server's keep-alive and race its close."""
        local = threading.local()
        clients: list[httpx.Client] = []

        def one(k: int) -> tuple[str, str]:
            c: httpx.Client | None = getattr(local, "client", None)
            if c is None:
                c = local.client = httpx.Client(base_url=self.url, timeout=60)
                clients.append(c)
            t = order[k]
            r = c.post("/v1/jobs", json=tiny(k), headers=self.auth(t))
            if r.status_code != 202:
                raise AssertionError(f"{t}'s job {k}: {r.status_code} {r.text[:300]}")
            return t, str(r.json()["id"])

        try:
            with ThreadPoolExecutor(threads) as pool:
                return list(pool.map(one, range(len(order))))
        finally:
            for c in clients:
                c.close()

    def read(self, made: list[tuple[str, str]], timeout: float) -> list[dict[str, Any]]:
        """Every job of ``made`` once final (or as it is when ``timeout`` passes)."""
        deadline = time.monotonic() + timeout
        out: list[dict[str, Any]] = []
        with httpx.Client(base_url=self.url, timeout=60) as c:
            for t, job_id in made:
                while True:
                    r = c.get(f"/v1/jobs/{job_id}", headers=self.auth(t))
                    job: dict[str, Any] = r.json() if r.status_code == 200 else {"id": job_id}
                    if job.get("status") in FINAL or time.monotonic() > deadline:
                        out.append({**job, "tenant": t})
                        break
                    time.sleep(0.2)
        return out


def interleaved(tenants: list[str], each: int) -> list[str]:
    """Each tenant ``each`` times, round robin (a, b, c, a, b, c, …)."""
    return [t for _ in range(each) for t in tenants]


def lost(jobs: list[dict[str, Any]]) -> list[str]:
    """The jobs that are missing or did not succeed."""
    return [
        f"{j['id']}: {j.get('status', 'missing')}" for j in jobs if j.get("status") != "succeeded"
    ]


def started_between(jobs: list[dict[str, Any]], start: float, end: float) -> int:
    """How many of ``jobs`` started in (start, end)."""
    return sum(1 for j in jobs if (s := stamp(j.get("started_at"))) and start < s < end)


def wait_s(job: dict[str, Any]) -> float:
    """How long the job waited in the queue."""
    started, created = stamp(job.get("started_at")), stamp(job["created_at"])
    assert started is not None and created is not None
    return started - created


def rss_mb(pid: int) -> float:
    """The resident memory of process ``pid`` (Linux)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0
