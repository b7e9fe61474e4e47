"""Patience: how long to wait before the next try of a request, shared by the two clients.

429 and 503 wait out ``Retry-After`` (and the ``RateLimit`` field's reset ``t``); the rate
limit is per key, so a client holds *every* request of its workers until then (``Gate``),
not only the one that was refused. Connection errors back off exponentially with full
jitter. A POST is retried only with an ``Idempotency-Key``, so a retry never makes a second
job."""

from __future__ import annotations

import asyncio
import email.utils
import random
import re
import threading
import time
from collections.abc import Mapping

RETRY_STATUSES = (429, 503)
RESET = re.compile(r"(?:^|[;,\s])t=(\d+(?:\.\d+)?)")


def header_delay(headers: Mapping[str, str]) -> float | None:
    """Seconds the service asked to wait: the larger of ``Retry-After`` (seconds or an HTTP
    date) and the ``RateLimit`` field's reset; None when it named none."""
    waits = []
    value = headers.get("retry-after")
    if value:
        try:
            waits.append(float(value))
        except ValueError:
            when = email.utils.parsedate_to_datetime(value) if value.strip() else None
            if when is not None:
                waits.append(when.timestamp() - time.time())
    limit = headers.get("ratelimit")
    if limit:
        found = RESET.search(limit)
        if found:
            waits.append(float(found.group(1)))
    return max(0.0, *waits) if waits else None


def backoff(attempt: int, base: float = 0.25, cap: float = 8.0) -> float:
    """The wait before retry ``attempt`` (1, 2, …) after a connection error: full jitter."""
    return random.uniform(0, min(cap, base * 2**attempt))


def spread(delay: float) -> float:
    """``delay`` plus up to 20 %: workers that were held together do not all come back in
    the same instant."""
    return delay * (1 + random.uniform(0, 0.2)) + random.uniform(0, 0.05)


class Gate:
    """The time before which no request of this client is sent (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._until = 0.0

    def hold(self, seconds: float) -> None:
        with self._lock:
            self._until = max(self._until, time.monotonic() + seconds)

    def left(self) -> float:
        with self._lock:
            return max(0.0, self._until - time.monotonic())

    def wait(self) -> None:
        while (left := self.left()) > 0:
            time.sleep(left)

    async def wait_async(self) -> None:
        while (left := self.left()) > 0:
            await asyncio.sleep(left)
