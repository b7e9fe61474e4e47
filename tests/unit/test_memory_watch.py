"""``service.core.memory``: the resident-memory reading the embedded supervisor and a Celery
worker's watcher share (DESIGN §28)."""

from __future__ import annotations

import os
import threading

from service.core.memory import MB, over_cap, rss_bytes, watch_self


def test_rss_is_resident_memory_and_grows_with_touched_pages() -> None:
    before = rss_bytes(os.getpid())
    assert before is not None and before > 0
    held = bytearray(64 * MB)
    for i in range(0, len(held), 4096):
        held[i] = 1
    after = rss_bytes(os.getpid())
    assert after is not None and after - before > 48 * MB
    assert over_cap(os.getpid(), after // MB - 16) is not None
    assert over_cap(os.getpid(), after // MB + 64) is None
    assert over_cap(os.getpid(), None) is None
    assert rss_bytes(2**22 + 12345) is None  # no such process


def test_watch_self_calls_back_once_the_process_passes_its_cap() -> None:
    rss = rss_bytes(os.getpid())
    assert rss is not None
    seen: list[int] = []
    passed = threading.Event()

    def over(now: int) -> None:
        seen.append(now)
        passed.set()

    watch_self(rss // MB + 32, over, every_s=0.01)
    assert not passed.wait(0.2)  # within the cap: no call
    held = bytearray(96 * MB)
    for i in range(0, len(held), 4096):
        held[i] = 1
    assert passed.wait(5)
    assert seen[0] > rss + 32 * MB
