"""Load benchmark: N concurrent small jobs over loopback against a real ``texgen serve``.

Each client task sends ``POST /v1/render`` (64², ~1k triangles, one of the three effects) and
waits for the frame; all tasks start together. Bounded in count (``--jobs``) and time
(``--deadline``). Prints the status codes, p50/p99 latency and jobs/s; exits 1 on any 5xx or
on a job that did not finish.

    .venv/bin/python bench/load.py [--jobs 200] [--workers 2] [--deadline 120]
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import httpx

from testing.launch import Server

LAYERS: list[dict[str, Any]] = [
    {"effect": "matrix", "texture": "t", "scroll_per_s": [0.1, 0]},
    {"effect": "projector", "texture": "t", "eye": [2, 2, 3], "target": [0, 0, 0]},
    {"effect": "sphere_map", "texture": "t"},
]


def scene(i: int) -> dict[str, Any]:
    return {
        "mesh": {"builtin": "sphere", "subdivisions": 4},
        "textures": {"t": {"builtin": "checker", "size": 64}},
        "layers": [LAYERS[i % 3]],
        "base_color": [1, 1, 1, 1 - (i % 997) / 1e4],
        "output": {"width": 64, "height": 64, "formats": ["png"], "texcoords": "none"},
    }


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    return [(LAYERS[i]["effect"], scene(i), None) for i in range(len(LAYERS))]


async def one(client: httpx.AsyncClient, i: int, start: asyncio.Event) -> tuple[int, float]:
    await start.wait()
    t0 = time.perf_counter()
    r = await client.post("/v1/render", json=scene(i), params={"wait_s": 600})
    if r.status_code == 200 and not r.content.startswith(b"\x89PNG"):
        return -1, 0.0
    return r.status_code, (time.perf_counter() - t0) * 1e3


async def run(url: str, jobs: int, deadline: float) -> tuple[list[tuple[int, float]], float]:
    limits = httpx.Limits(max_connections=jobs, max_keepalive_connections=jobs)
    async with httpx.AsyncClient(base_url=url, timeout=deadline, limits=limits) as client:
        start = asyncio.Event()
        tasks = [asyncio.create_task(one(client, i, start)) for i in range(jobs)]
        await asyncio.sleep(0.2)
        t0 = time.perf_counter()
        start.set()
        results = await asyncio.wait_for(asyncio.gather(*tasks), deadline)
        return list(results), time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--jobs", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--deadline", type=float, default=120.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        srv = Server(Path(tmp), workers=args.workers, queue_capacity=max(256, args.jobs)).start()
        try:
            results, wall = asyncio.run(run(srv.url, args.jobs, args.deadline))
            with srv.client() as c:
                metrics = c.get("/metrics").text
        finally:
            srv.stop()
    codes = collections.Counter(code for code, _ in results)
    ok = sorted(ms for code, ms in results if code == 200)
    print(f"{args.jobs} concurrent POST /v1/render, {args.workers} workers, loopback")
    print("| status | count |\n|---|---|")
    for code, n in sorted(codes.items()):
        print(f"| {code} | {n} |")
    if ok:
        p99 = ok[min(len(ok) - 1, round(0.99 * (len(ok) - 1)))]
        print("\n| p50 ms | p99 ms | max ms | jobs/s |\n|---|---|---|---|")
        print(f"| {statistics.median(ok):.0f} | {p99:.0f} | {ok[-1]:.0f} | {len(ok) / wall:.1f} |")
    restarts = [ln for ln in metrics.splitlines() if ln.startswith("texgen_worker_restarts_total")]
    print(f"\n{restarts[0] if restarts else 'no restart metric'}; wall {wall:.1f} s")
    bad = sum(n for code, n in codes.items() if code >= 500 or code < 0)
    return 1 if bad or codes[200] != args.jobs else 0


if __name__ == "__main__":
    sys.exit(main())
