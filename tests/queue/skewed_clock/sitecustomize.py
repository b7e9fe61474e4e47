"""A host clock that is wrong by ``TEXGEN_TEST_CLOCK_SKEW_S`` seconds, for the processes a
test starts with this folder on ``PYTHONPATH`` (Python imports ``sitecustomize`` at start):
``time.time`` — what every host-clock read in Texgen, Celery and the libraries goes through —
runs that far ahead (or behind, negative). Nothing else is changed; Redis keeps its own clock.
Used by tests/queue/test_redis_drills.py's one-clock drill only."""

from __future__ import annotations

import os
import time

_SKEW = float(os.environ.get("TEXGEN_TEST_CLOCK_SKEW_S", "0"))
_host = time.time


def _skewed() -> float:
    return _host() + _SKEW


if _SKEW:
    time.time = _skewed
