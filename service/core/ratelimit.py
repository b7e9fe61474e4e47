"""The rate limit per key (DESIGN §18): one budget however many API processes run.

``limits`` keeps the count — in this process's memory for the embedded back-end (one API
process: a moving window of its own clock), in Redis for the distributed one (every API
process counts in the same window). There it is ``limits``' sliding-window counter, whose
windows Redis ages by its own key expiry (PTTL) — one clock for every API process, as DESIGN
§28 asks of rolling windows; the moving window would stamp each hit with its host's clock,
so a host whose clock runs ahead would hold every other host's budget for the difference.
A rate r with burst b is "b per ⌈b / r⌉ seconds": a key may spend its burst at once, then
waits for the window to move. Over it: 429 with ``Retry-After`` and the IETF
draft's ``RateLimit-Policy`` / ``RateLimit`` fields (draft-ietf-httpapi-ratelimit-headers)."""

from __future__ import annotations

import math
import time

from limits import RateLimitItemPerSecond
from limits.storage import storage_from_string
from limits.strategies import (
    MovingWindowRateLimiter,
    RateLimiter,
    SlidingWindowCounterRateLimiter,
)

from service.core.errors import ProblemError

POLICY = "burst"
RATE_LIMITED = "urn:texgen:problem:rate-limited"


class RateLimit:
    def __init__(self, per_s: float, burst: int, storage_uri: str = "memory://") -> None:
        self.window_s = max(1, math.ceil(burst / per_s))
        self.item = RateLimitItemPerSecond(burst, self.window_s, namespace="texgen-rate")
        storage = storage_from_string(storage_uri)
        on_redis = storage_uri.startswith(("redis://", "rediss://", "redis+"))
        strategy = SlidingWindowCounterRateLimiter if on_redis else MovingWindowRateLimiter
        self.limiter: RateLimiter = strategy(storage)
        self.burst = burst

    def check(self, key_id: str) -> None:
        """Count one request of ``key_id``; a 429 problem when over its budget."""
        if self.limiter.hit(self.item, key_id):
            return
        stats = self.limiter.get_window_stats(self.item, key_id)
        wait = max(1, math.ceil(stats.reset_time - time.time()))
        raise ProblemError(
            429,
            f"over the rate limit of {self.burst} requests per {self.window_s} s for this key",
            type=RATE_LIMITED,
            headers={
                "Retry-After": str(wait),
                "RateLimit-Policy": f'"{POLICY}";q={self.burst};w={self.window_s}',
                "RateLimit": f'"{POLICY}";r={stats.remaining};t={wait}',
            },
        )
