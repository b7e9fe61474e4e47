"""The Redis-killed drill (DESIGN §28) at benchmark size: ``--jobs`` tiny jobs submitted at
a steady rate (each retried with its Idempotency-Key after a 503) while the private
redis-server (AOF, ``appendfsync always``) is SIGKILLed and restarted after outages of 0.05 to
6 s, under ``texgen serve --broker`` and 2 ``texgen worker`` processes (2 children each).
Prints the answers (any but 200 / 202 / 503 is a failure), the jobs lost (not succeeded),
whether each worker process lived, and how often Celery's worker stopped on its own and
``texgen worker`` started it again.

    .venv/bin/python bench/redis_kill.py [--jobs 120]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tests.queue.deploy import CeleryDeployment
from tests.queue.test_redis_drills import Submitter

OUTAGES = [(0.3, 0.2), (3.0, 0.5), (0.05, 0.05), (6.0, 1.0), (0.5, 0.1), (2.0, 0.3)]
"""(seconds down, seconds up before it) of each kill."""


def unhandled(log: str) -> list[str]:
    """The last lines of each unhandled error's traceback in the API's JSON log."""
    import json

    out = []
    for line in log.splitlines():
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if rec.get("msg") == "unhandled error":
            out.append(" | ".join(str(rec.get("exc", "")).strip().splitlines()[-3:]))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=120)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = CeleryDeployment(Path(tmp), workers=2, concurrency=2, time_limit_s=30).start()
        try:
            with d.client() as c, ThreadPoolExecutor(8) as pool:
                sub = Submitter(c, every=0.1)
                futs = list(map(pool.submit, [sub] * args.jobs, range(args.jobs)))
                for down, up in OUTAGES:
                    time.sleep(up)
                    d.redis.stop(hard=True)
                    time.sleep(down)
                    d.redis.start()
                for f in futs:
                    f.result()
                jobs = [c.get(f"/v1/jobs/{i}").json() for i in sub.ids.values()]
                deadline = time.monotonic() + 90
                while time.monotonic() < deadline and any(
                    j["status"] not in ("succeeded", "failed") for j in jobs
                ):
                    time.sleep(1)
                    jobs = [c.get(f"/v1/jobs/{i}").json() for i in sub.ids.values()]
            alive = [w.proc is not None and w.proc.poll() is None for w in d.workers]
            logs = "".join(w.log.read_text() for w in d.workers)
            errors = unhandled(d.api.log.read_text())
        finally:
            d.stop()
    states = Counter(j["status"] for j in jobs)
    print(f"{args.jobs} submits, Redis SIGKILLed {len(OUTAGES)} times (down 0.05–6 s)")
    print(f"  answers: {dict(sub.codes)}   wrong: {len(sub.wrong)}")
    print(f"  jobs: {dict(states)}   lost: {args.jobs - states['succeeded']}")
    print(f"  worker processes alive: {alive}")
    print(
        f"  Celery 'Unrecoverable error' exits: {logs.count('Unrecoverable error')},"
        f" restarted by texgen worker: {logs.count('starting it again')}"
    )
    for w in sub.wrong[:5]:
        print("  wrong:", w)
    for e in errors[:5]:
        print("  the API's unhandled error:", e)
    return 0 if not sub.wrong and states["succeeded"] == args.jobs and all(alive) else 1


if __name__ == "__main__":
    raise SystemExit(main())
