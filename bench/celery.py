"""Celery back-end against the embedded pool, in one run: throughput with 1 and 2 worker
processes each (target: within 10%), and the broker hop's added latency for a tiny job.

    .venv/bin/python bench/celery.py [--jobs 12] [--runs 30]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from testing.launch import RedisServer, Server, Worker

CORES = os.cpu_count() or 1
BENCH = Path(__file__).resolve().parent


def bench_service() -> Any:
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_service", BENCH / "service.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def batches(srv: Server, jobs: int, rounds: int, bs: Any) -> float:
    rates = []
    with srv.client() as c:
        for i in range(4):
            bs.wait_done(c, c.post("/v1/jobs", json=bs.medium(80_000 + i)).json()["id"])
        for r in range(rounds):
            t0 = time.perf_counter()
            ids = [
                c.post("/v1/jobs", json=bs.medium(r * 1000 + i)).json()["id"] for i in range(jobs)
            ]
            for job_id in ids:
                assert bs.wait_done(c, job_id)["status"] == "succeeded"
            rates.append(jobs / (time.perf_counter() - t0))
    return statistics.median(rates)


def latency(srv: Server, runs: int, bs: Any) -> float:
    with srv.client() as c:
        for i in range(5):
            c.post("/v1/render", json=bs.tiny(i)).raise_for_status()
        times = []
        for i in range(runs):
            t0 = time.perf_counter()
            c.post("/v1/render", json=bs.tiny(500 + i)).raise_for_status()
            times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--jobs", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--runs", type=int, default=30)
    args = ap.parse_args()
    bs = bench_service()
    rows = []
    lat: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for n in (1, 2):
            share = str(max(1, CORES // n))
            srv = Server(root / f"e{n}", workers=n).start()
            try:
                embedded = batches(srv, args.jobs, args.rounds, bs)
                if n == 2:
                    lat["embedded"] = latency(srv, args.runs, bs)
            finally:
                srv.stop()
            redis = RedisServer(root / f"r{n}").start()
            env = {
                "TEXGEN_DATA_DIR": str(root / f"c{n}"),
                "TEXGEN_BROKER": redis.url,
                "TEXGEN_GL_THREADS": share,
                "TEXGEN_ENCODE_THREADS": share,
            }
            workers = [Worker(root, redis.url, env, 1).start() for _ in range(n)]
            api = Server(root / f"c{n}", workers=n, broker=redis.url).start()
            try:
                celery = batches(api, args.jobs, args.rounds, bs)
                if n == 2:
                    lat["celery"] = latency(api, args.runs, bs)
            finally:
                api.stop()
                for w in workers:
                    w.stop()
                redis.stop()
            rows.append((n, embedded, celery))
    print(
        f"Throughput, median of {args.rounds} batches of {args.jobs} jobs"
        " (16k triangles, 512², 4 frames PNG + npz), llvmpipe, "
        f"{CORES} cores, threads per worker = cores / workers:"
    )
    print("| worker processes | embedded jobs/s | Celery jobs/s | Celery / embedded |")
    print("|---|---|---|---|")
    for n, e, c in rows:
        print(f"| {n} | {e:.2f} | {c:.2f} | {c / e:.2f} |")
    print(f"\nTiny job (1024 triangles, 256², PNG), POST /v1/render, median of {args.runs}:")
    print("| back-end | ms |\n|---|---|")
    print(f"| embedded | {lat['embedded']:.1f} |\n| Celery on Redis | {lat['celery']:.1f} |")
    print(f"broker hop adds {lat['celery'] - lat['embedded']:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
