"""What ``appendfsync always`` costs a submit (DESIGN §28), against ``everysec``, in one run:
one private redis-server (AOF on) under ``texgen serve --broker`` with no worker, so every
submit is a queued job (its Lua script, its audit record, its Celery ticket); the fsync policy
is switched with ``CONFIG SET`` between rounds, interleaved (always, everysec, always, …) so
both see the same machine load. Prints the submit latency per policy (p50 / p90 / p99 over
every round) and the ratio.

    .venv/bin/python bench/redis_fsync.py [--rounds 6] [--submits 100]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import redis

from testing.launch import RedisServer, Server

POLICIES = ("always", "everysec")


def doc(i: int) -> dict[str, object]:
    """A tiny scene, different each time (no result cache, no idempotent replay)."""
    return {
        "mesh": {"builtin": "cube"},
        "textures": {"grid": {"builtin": "uv-grid", "size": 8}},
        "layers": [{"effect": "matrix", "texture": "grid", "scroll_per_s": [i / 1e6, 0]}],
        "frames": {"times": [0.0]},
        "output": {"width": 8, "height": 8},
    }


def scenes(assets: object) -> list[tuple[str, dict[str, object], None]]:
    """The submitted scenes (tests/unit/test_bench_scenes.py validates them)."""
    return [(f"submit {i}", doc(i), None) for i in (0, 1, 99)]


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=6, help="rounds of each policy, interleaved")
    ap.add_argument("--submits", type=int, default=100, help="submits per round")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        r = RedisServer(root / "redis").start()
        srv = Server(
            root / "api",
            workers=1,
            broker=r.url,
            queue_capacity=10**7,
            rate_per_s=10**6,
            rate_burst=10**6,
            result_cache=0,
        ).start(wait_ready=False)
        conf = redis.Redis(port=r.port)
        took: dict[str, list[float]] = {p: [] for p in POLICIES}
        n = 0
        try:
            with srv.client() as c:
                for _ in range(20):  # warm up: connections, scripts, the first fsyncs
                    c.post("/v1/jobs", json=doc(n := n + 1))
                for k in range(args.rounds * len(POLICIES)):
                    policy = POLICIES[k % len(POLICIES)]
                    conf.config_set("appendfsync", policy)
                    for _ in range(args.submits):
                        t = time.perf_counter()
                        got = c.post("/v1/jobs", json=doc(n := n + 1))
                        took[policy].append(time.perf_counter() - t)
                        assert got.status_code == 202, got.text
        finally:
            srv.stop()
            r.stop()
    print(f"submit latency, {args.rounds} × {args.submits} submits per policy, interleaved")
    print(f"{'appendfsync':<12} {'p50 ms':>8} {'p90 ms':>8} {'p99 ms':>8} {'mean ms':>8}")
    for p in POLICIES:
        xs = took[p]
        print(
            f"{p:<12} {pct(xs, 0.5) * 1e3:8.2f} {pct(xs, 0.9) * 1e3:8.2f}"
            f" {pct(xs, 0.99) * 1e3:8.2f} {statistics.fmean(xs) * 1e3:8.2f}"
        )
    a, e = (statistics.median(took[p]) for p in POLICIES)
    print(f"always / everysec (p50): {a / e:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
