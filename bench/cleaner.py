"""What the cleaner's listing costs (DESIGN §20, §28): every ``cleanup_interval_s`` (60 s)
``ResultStore.clean`` lists the results prefix — each job's folder, then each attempt's
files — to find attempts that died before their manifest. This prints the time of one
``clean`` pass against the number of published jobs (one attempt of 3 small files each), on
the local file system and on an S3 store (SeaweedFS ``weed mini`` on loopback), so the
interval's cost can be read per job.

    .venv/bin/python bench/cleaner.py [--jobs 1000 5000] [--s3-jobs 200 1000]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # bench/service.py: not ours

from service.files.results import ResultStore
from testing.launch import WEED, S3Server


def fill(store: ResultStore, n: int, scratch: Path, start: int = 0) -> None:
    for k in range(start, n):
        tmp = scratch / f"t{k}"
        scratch.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()
        for name in ("frame_0000.png", "report.json", "texcoords.npz"):
            (tmp / name).write_bytes(os.urandom(64))
        store.publish(tmp, f"job{k:06d}")


def timed_clean(store: ResultStore, runs: int = 3) -> float:
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        gone = store.clean(3600.0)
        best = min(best, time.perf_counter() - t0)
        assert not gone  # every attempt is published: nothing to remove
    return best


def series(label: str, store: ResultStore, sizes: list[int], scratch: Path) -> None:
    made = 0
    for n in sizes:
        fill(store, n, scratch, made)
        made = n
        s = timed_clean(store)
        print(f"| {label} | {n} | {s * 1e3:.0f} | {s / n * 1e6:.0f} | {s / 60 * 100:.2f} % |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, nargs="+", default=[1000, 5000])
    ap.add_argument("--s3-jobs", type=int, nargs="+", default=[200, 1000])
    args = ap.parse_args()
    print("| store | jobs | one clean pass, ms (best of 3) | µs per job | of a 60 s interval |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        series("local", ResultStore(root / "results"), args.jobs, root / "scratch-local")
        if WEED and args.s3_jobs:
            server = S3Server(root / "weed").start()
            try:
                env = server.env()
                for k in ("AWS_ACCESS_KEY_ID", "AWS_SECRET_ACCESS_KEY", "AWS_REGION"):
                    os.environ[k] = env[k]
                store = ResultStore(env["TEXGEN_RESULT_STORE"], server.endpoint)
                series("s3 (weed mini)", store, args.s3_jobs, root / "scratch-s3")
            finally:
                server.stop()


if __name__ == "__main__":
    main()
