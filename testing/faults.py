"""Test-only faults a job can ask for with ``X-Texgen-Fault`` when the service runs with
``TEXGEN_FAULT_INJECTION=1``: the worker calls ``inject`` after each frame."""

from __future__ import annotations

import ctypes
import os
import signal
import time

FAULTS = ("slow", "crash", "segfault", "hang", "balloon")
BALLOON_MB = 768
"""What ``balloon`` makes resident after the first frame (then it waits to be killed)."""


def inject(fault: str | None, frame: int) -> None:
    """Triggered after the first frame (``slow``: after every frame)."""
    if fault is None:
        return
    if fault == "slow":
        time.sleep(0.25)
    elif frame >= 1 and fault == "crash":
        os.kill(os.getpid(), signal.SIGKILL)
    elif frame >= 1 and fault == "segfault":
        ctypes.string_at(0)
    elif frame >= 1 and fault == "balloon":
        held = bytearray(BALLOON_MB << 20)  # zero pages are not resident: touch each one
        for i in range(0, len(held), 4096):
            held[i] = 1
        while True:
            time.sleep(3600)
    elif frame >= 1 and fault == "hang":
        while True:
            time.sleep(3600)
