"""A GL worker's resident memory and its cap (DESIGN §28: ``TEXGEN_WORKER_MEMORY_MB``).

The cap is on *resident* memory (``VmRSS``): an idle llvmpipe worker already maps ≈ 0.8 GB of
address space it never touches, so ``RLIMIT_AS`` would refuse work a machine can do, and a
job that needs too much would die in an allocation anywhere (a segfault in Mesa, say) rather
than fail with a reason. The supervisor — the embedded pool's thread, or a watcher thread in
a Celery worker's child (``watch_self``) — reads the RSS every tick and kills a worker over
the cap; its job fails at once with kind ``memory`` (not retried: the same scene would pass it
again), and the worker is replaced. Linux only (``/proc``); elsewhere nothing is watched."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

MB = 1 << 20


def rss_bytes(pid: int) -> int | None:
    """The resident set of process ``pid`` (None: gone, or no ``/proc``)."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024  # kB
    except (OSError, ValueError):
        return None
    return None


def over_cap(pid: int, cap_mb: int | None) -> int | None:
    """``pid``'s RSS in bytes when it is over ``cap_mb`` (None: within it, or no cap)."""
    if not cap_mb:
        return None
    rss = rss_bytes(pid)
    return rss if rss is not None and rss > cap_mb * MB else None


def over_message(cap_mb: int, rss: int) -> str:
    """The job's error: what the worker used against what it may."""
    return (
        f"the worker passed its memory cap of {cap_mb} MB (TEXGEN_WORKER_MEMORY_MB):"
        f" {rss / MB:.0f} MB resident; a smaller scene (output, supersample, MSAA, textures)"
        " fits"
    )


def watch_self(
    cap_mb: int | None,
    on_over: Callable[[int], None],
    every_s: float = 0.1,
    stop: threading.Event | None = None,
) -> None:
    """In a worker process that has no supervisor watching it (a Celery child, for the
    length of a job: until ``stop`` is set): a daemon thread that calls ``on_over(rss)`` once
    when this process passes ``cap_mb`` — which records the job's failure and ends the
    process."""
    if not cap_mb:
        return
    pid = os.getpid()

    def watch() -> None:
        while stop is None or not stop.is_set():
            rss = over_cap(pid, cap_mb)
            if rss is not None:
                on_over(rss)
                return
            time.sleep(every_s)

    threading.Thread(target=watch, name="memory-watch", daemon=True).start()
