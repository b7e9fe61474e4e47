"""The load drill (DESIGN §28) on the Celery back-end: a private redis-server, ``texgen serve
--broker`` with keys on, and 2 ``texgen worker`` processes (one GL child each).

1. ``--tenants`` tenants × ``--jobs`` tiny (8², one frame) jobs each, submitted interleaved:
   how many were lost (not found, or not succeeded), the jobs/s, and the API's resident
   memory sampled every second (start, peak, end: flat means no growth with the job count).
2. One tenant queues a ``--backlog`` of jobs; meanwhile ``--probes`` tenants with one job
   each arrive one after another: the wait (queued → started) of a one-job tenant behind the
   backlog, p50 / p99, and the backlog's own jobs still queued at the end of it.

    .venv/bin/python bench/tenant_load.py [--tenants 100] [--jobs 50] [--backlog 1000]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from testing.launch import RedisServer, Server, Worker
from testing.tenant_load import Tenants, interleaved, lost, rss_mb, wait_s


def admin_key(broker: str) -> str:
    import json

    cmd = [sys.executable, "-m", "service.cli", "keys", "create", "--broker", broker]
    cmd += ["--tenant", "ops", "--scope", "admin"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=120).stdout
    return str(json.loads(out)["key"])


def sampler(pid: int, into: list[float], stop: threading.Event) -> None:
    while not stop.wait(1.0):
        into.append(rss_mb(pid))


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tenants", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=50, help="jobs per tenant")
    ap.add_argument("--backlog", type=int, default=1000, help="the big tenant's jobs")
    ap.add_argument("--probes", type=int, default=20, help="one-job tenants behind it")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        r = RedisServer(root / "redis").start()
        settings = {"broker": r.url, "auth": "keys", "rate_per_s": 10**6, "rate_burst": 10**6,
                    "result_cache": 0, "queue_capacity": 10**6}  # fmt: skip
        env = {f"TEXGEN_{k.upper()}": str(v) for k, v in settings.items()}
        workers = [
            Worker(root, r.url, {**env, "TEXGEN_DATA_DIR": str(root / f"w{k}")}, 1).start()
            for k in range(args.workers)
        ]
        api = Server(root / "api", workers=args.workers, **settings).start()
        assert api.proc is not None
        rss: list[float] = []
        stop = threading.Event()
        threading.Thread(target=sampler, args=(api.proc.pid, rss, stop), daemon=True).start()
        try:
            load = Tenants(api.url, admin_key(r.url))
            names = [f"t{k:03d}" for k in range(args.tenants)]
            load.make([*names, "big", *(f"solo{k}" for k in range(args.probes))])
            t0 = time.monotonic()
            made = load.submit(interleaved(names, args.jobs))
            jobs = load.read(made, timeout=3600)
            took = time.monotonic() - t0
            gone = lost(jobs)
            rss_phase1 = list(rss)
            backlog = load.submit(["big"] * args.backlog)
            probes = []
            for k in range(args.probes):
                (probe,) = load.submit([f"solo{k}"])
                (job,) = load.read([probe], timeout=600)
                probes.append(job)
            rest = load.read(backlog, timeout=3600)
        finally:
            stop.set()
            api.stop()
            for w in workers:
                w.stop()
            r.stop()
    n = len(made)
    print(f"{args.tenants} tenants × {args.jobs} jobs, {args.workers} workers (Celery)")
    print(f"  lost: {len(gone)} of {n}   {n / took:.1f} jobs/s   ({took:.0f} s)")
    print(
        f"  API RSS MB: start {rss_phase1[0]:.0f}  peak {max(rss_phase1):.0f}"
        f"  end {rss_phase1[-1]:.0f}  (after the backlog too: {rss[-1]:.0f})"
    )
    waits = [wait_s(j) for j in probes]
    still = sum(1 for j in rest if j.get("status") != "succeeded")
    print(f"a one-job tenant behind a {args.backlog}-job tenant's backlog ({args.probes} probes)")
    print(
        f"  wait p50 {statistics.median(waits):.2f} s  p99 {pct(waits, 0.99):.2f} s"
        f"  (max {max(waits):.2f} s; backlog lost: {still})"
    )
    for line in gone[:10]:
        print("  lost:", line)
    return 1 if gone or still else 0


if __name__ == "__main__":
    raise SystemExit(main())
