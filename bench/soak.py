"""Soak benchmark (DESIGN §20): 8 clients × 60 jobs against ``texgen serve`` with 2 workers on a
bucket (a private SeaweedFS on loopback), then retention. Prints jobs lost (target 0), submit
latency p50/p99, each worker's RSS growth from job 50 to the last (target ≤ 10 %), and the
bucket's bytes once retention has run (target 0).

    .venv/bin/python bench/soak.py [--clients 8] [--jobs 60] [--retention 15]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


from testing.launch import S3Server, Server

TERMINAL = ("succeeded", "failed", "cancelled")


def scene(client: int, k: int) -> dict[str, Any]:
    """A small job (1k triangles, 64², one PNG frame and coordinates), a colour of its own."""
    return {
        "mesh": {"builtin": "sphere", "subdivisions": 4},
        "textures": {"t": {"builtin": "checker", "size": 64}},
        "layers": [{"effect": "matrix", "texture": "t", "scroll_per_s": [0.1, 0]}],
        "base_color": [1, 1 - client / 16, 1 - k / 128, 1],
        "output": {"width": 64, "height": 64, "formats": ["png"], "texcoords": "npz"},
    }


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """The soak's scenes (tests/unit/test_bench_scenes.py validates them)."""
    return [(f"soak {n}/{k}", scene(n, k), None) for n in (0, 7) for k in (0, 59)]


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def bucket_bytes(s3: S3Server) -> int:
    from service.files.results import ResultStore

    store = ResultStore("s3://texgen/results", s3.endpoint)
    try:
        found = store.fs.find(store.root, detail=True)
    except FileNotFoundError:
        return 0
    return sum(int(info.get("size") or 0) for info in found.values() if info["type"] == "file")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=60, help="per client")
    ap.add_argument("--retention", type=float, default=15.0, help="TEXGEN_RETENTION_S")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        s3 = S3Server(root / "weed").start()
        env = s3.env()
        for name, value in env.items():
            if name.startswith("AWS_"):
                os.environ[name] = value
        srv = Server(
            root / "api",
            workers=2,
            result_store=env["TEXGEN_RESULT_STORE"],
            asset_store=env["TEXGEN_ASSET_STORE"],
            s3_endpoint_url=s3.endpoint,
            retention_s=args.retention,
            cleanup_interval_s=1.0,
            queue_capacity=1000,
        ).start()
        try:
            run(srv, s3, args)
        finally:
            srv.stop()
            s3.stop()


def run(srv: Server, s3: S3Server, args: argparse.Namespace) -> None:
    pids = srv.worker_pids()
    submit_ms: list[float] = []
    finished: dict[str, str] = {}
    done_count = [0]
    rss_at_50: dict[int, int] = {}
    lock = threading.Lock()

    def client(n: int) -> None:
        with srv.client() as c:
            for k in range(args.jobs):
                t0 = time.perf_counter()
                r = c.post("/v1/jobs", json=scene(n, k), params={"cache": "false"})
                with lock:
                    submit_ms.append((time.perf_counter() - t0) * 1e3)
                if r.status_code != 202:
                    with lock:
                        finished[f"refused-{n}-{k}"] = str(r.status_code)
                    continue
                job_id = r.json()["id"]
                while (status := c.get(f"/v1/jobs/{job_id}").json()["status"]) not in TERMINAL:
                    time.sleep(0.02)
                with lock:
                    finished[job_id] = status
                    done_count[0] += 1
                    if done_count[0] == 50:
                        rss_at_50.update({p: rss_kib(p) for p in pids})

    t0 = time.perf_counter()
    threads = [threading.Thread(target=client, args=(n,)) for n in range(args.clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    rss_end = {p: rss_kib(p) for p in pids}
    alive = [p for p in pids if p in srv.worker_pids()]  # a replaced worker restarts its RSS
    stored = bucket_bytes(s3)
    deadline = time.monotonic() + args.retention + 30
    while time.monotonic() < deadline and (left := bucket_bytes(s3)) > 0:
        time.sleep(1.0)
    left = bucket_bytes(s3)
    total = args.clients * args.jobs
    lost = total - sum(1 for s in finished.values() if s == "succeeded")
    growth = [100.0 * (rss_end[p] - rss_at_50[p]) / rss_at_50[p] for p in alive if rss_at_50.get(p)]
    q = statistics.quantiles(submit_ms, n=100)
    print(
        f"Soak: {args.clients} clients × {args.jobs} jobs (64², 1k triangles, PNG + npz), the API"
        f" + 2 workers on a SeaweedFS bucket (loopback), retention {args.retention:g} s;"
        f" {os.cpu_count()} cores; {wall:.0f} s, {total / wall:.1f} jobs/s\n"
    )
    print("| figure | value | target |\n|---|---|---|")
    print(f"| jobs lost (not succeeded) | {lost} of {total} | 0 |")
    print(f"| submit latency p50 / p99 | {statistics.median(submit_ms):.1f} / {q[98]:.1f} ms | |")
    print(
        "| worker RSS, job 50 → last | "
        + ", ".join(f"{rss_at_50[p] // 1024} → {rss_end[p] // 1024} MiB" for p in alive)
        + f" ({max(growth, default=0):+.1f} % at most) | ≤ +10 % |"
    )
    print(f"| bucket bytes after the jobs / after retention | {stored} / {left} | 0 after |")


if __name__ == "__main__":
    main()
