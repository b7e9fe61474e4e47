"""One clock for the rate limit (DESIGN §28: rolling windows use the store's clock): on the
distributed back-end every API process counts a key's requests in Redis, in windows Redis
ages by its own key expiry. An API process whose host clock runs 40 s ahead (its
``time.time`` skewed by tests/queue/skewed_clock) spends a key's burst; a process on a right
clock sees the budget spent (one budget), and has it again once the windows have moved by
Redis' clock — with hits stamped by the hosts' clocks the ahead host's would count for 40 s
more, holding every other host's budget."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from service.core.errors import ProblemError
from service.core.ratelimit import RateLimit
from testing.launch import RedisServer
from tests.queue.conftest import need_redis

ROOT = Path(__file__).resolve().parents[2]
SKEWED = Path(__file__).parent / "skewed_clock"
PER_S, BURST = 5.0, 10


def spend_burst_ahead(url: str, skew_s: float) -> None:
    code = (
        "from service.core.ratelimit import RateLimit\n"
        f"r = RateLimit({PER_S}, {BURST}, {url!r})\n"
        f"for _ in range({BURST}): r.check('key')\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SKEWED), "TEXGEN_TEST_CLOCK_SKEW_S": str(skew_s)}
    subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, check=True, timeout=60)


@pytest.mark.parametrize("skew_s", [40.0, -40.0])
def test_a_host_clock_off_by_40_s_holds_no_other_hosts_budget(
    tmp_path: Path, skew_s: float
) -> None:
    need_redis()
    server = RedisServer(tmp_path / "redis").start()
    try:
        spend_burst_ahead(server.url, skew_s)
        here = RateLimit(PER_S, BURST, server.url)
        with pytest.raises(ProblemError) as refused:
            here.check("key")  # one budget: the other process spent it
        assert refused.value.status == 429
        assert 1 <= int(refused.value.headers["Retry-After"]) <= 2 * here.window_s
        time.sleep(2 * here.window_s + 0.5)  # the windows moved on (Redis' clock)
        for _ in range(BURST // 2):
            here.check("key")
        here.check("other")  # per key
    finally:
        server.stop()
