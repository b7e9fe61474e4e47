"""Webhook delivery (DESIGN §19) over loopback, on the embedded back-end and (with
redis-server on the PATH) the distributed one:

- latency: a job's end (its ``finished_at``) → the receiver has its ``job.succeeded``,
  p50 / p90 / p99 over ``--jobs`` small jobs run one after another (target p50 ≤ 100 ms);
- drain: ``--pending`` pings made while the receiver is down (each attempt refused, retried
  after ``--retry-s``), then the receiver comes up: seconds until every one is delivered, and
  deliveries per second.

    .venv/bin/python bench/webhooks.py [--jobs 40] [--pending 1000] [--retry-s 1]
"""

from __future__ import annotations

import argparse
import datetime as dt
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from testing.launch import REDIS, RedisServer, Server, Worker, free_port
from testing.receiver import Receiver

SCENE = {
    "mesh": {"builtin": "cube"},
    "textures": {"grid": {"builtin": "uv-grid", "size": 16}},
    "layers": [{"effect": "matrix", "texture": "grid"}],
    "output": {"width": 16, "height": 16, "formats": ["png"]},
}


def scenes(assets: Path | None) -> list[tuple[str, dict[str, Any], Any]]:
    """The scene this benchmark submits (tests/unit/test_bench_scenes.py validates it)."""
    return [("latency job", {**SCENE, "base_color": [1, 1, 1, 0.5]}, None)]


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def wait(cond: Any, timeout: float, every: float = 0.01) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise TimeoutError(cond)
        time.sleep(every)


def latency(c: httpx.Client, jobs: int) -> list[float]:
    r = Receiver().start()
    try:
        c.post("/v1/webhooks", json={"url": r.url, "events": ["job.succeeded"]}).raise_for_status()
        out = []
        for k in range(jobs):
            job = c.post("/v1/jobs", json={**SCENE, "base_color": [1, 1, 1, k / jobs]}).json()
            wait(lambda n=k: len(r.received()) > n, 60)
            done = c.get(f"/v1/jobs/{job['id']}").json()
            end = dt.datetime.fromisoformat(done["finished_at"]).timestamp()
            out.append((r.received()[k].at - end) * 1e3)
        return out
    finally:
        r.stop()


def drain(c: httpx.Client, pending: int) -> tuple[float, float]:
    port = free_port()
    hook = c.post("/v1/webhooks", json={"url": f"http://127.0.0.1:{port}/hook",
                                        "events": ["job.failed"]}).json()  # fmt: skip
    for _ in range(pending):
        c.post(f"/v1/webhooks/{hook['id']}/ping").raise_for_status()

    def pending_now() -> float:
        for line in c.get("/metrics").text.splitlines():
            if line.startswith("texgen_webhook_deliveries_pending "):
                return float(line.split()[1])
        return -1.0

    wait(lambda: pending_now() == pending, 60, 0.1)
    time.sleep(1.0)  # every one has been refused at least once by now
    r = Receiver().start(port)
    try:
        t0 = time.monotonic()
        wait(lambda: len({g.headers["webhook-id"] for g in r.received()}) >= pending, 300, 0.02)
        took = time.monotonic() - t0
        return took, len(r.received())
    finally:
        r.stop()


def run(kind: str, args: argparse.Namespace) -> dict[str, Any]:
    root = Path(tempfile.mkdtemp(prefix=f"texgen-bench-webhooks-{kind}-"))
    env = {
        "webhook_allow_http": 1,
        "webhook_retry_s": ",".join([str(args.retry_s)] * 20),
        "result_cache": 0,
        "rate_per_s": 100000,
        "rate_burst": 100000,
    }
    redis = worker = None
    if kind == "celery":
        redis = RedisServer(root / "redis").start()
        env["broker"] = redis.url
        worker_env = {f"TEXGEN_{k.upper()}": str(v) for k, v in env.items()}
        worker_env["TEXGEN_DATA_DIR"] = str(root / "worker")
        worker = Worker(root, redis.url, worker_env, 2).start()
    api = Server(root / "data", workers=2, **env).start()
    try:
        with api.client() as c:
            lat = latency(c, args.jobs)
            took, got = drain(c, args.pending)
    finally:
        api.stop()
        if worker:
            worker.stop()
        if redis:
            redis.stop()
    return {"kind": kind, "lat": lat, "drain_s": took, "requests": got}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--jobs", type=int, default=40)
    ap.add_argument("--pending", type=int, default=1000)
    ap.add_argument("--retry-s", type=float, default=1.0)
    ap.add_argument("--embedded-only", action="store_true")
    args = ap.parse_args()
    kinds = ["embedded"] + ([] if args.embedded_only or not REDIS else ["celery"])
    rows = [run(k, args) for k in kinds]
    print(f"\njob end → receiver (ms, {args.jobs} jobs) and draining {args.pending} pending"
          f" deliveries (retry delay {args.retry_s:g} s ±20 %)\n")  # fmt: skip
    print("| back-end | p50 | p90 | p99 | max | drain s | deliveries/s | requests |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        lat = r["lat"]
        print(f"| {r['kind']} | {statistics.median(lat):.1f} | {pct(lat, 0.9):.1f} |"
              f" {pct(lat, 0.99):.1f} | {max(lat):.1f} | {r['drain_s']:.2f} |"
              f" {args.pending / r['drain_s']:.0f} | {r['requests']} |")  # fmt: skip


if __name__ == "__main__":
    main()
