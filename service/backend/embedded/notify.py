"""Wake asyncio waiters (SSE streams, POST /v1/render) when a job changes, from any thread."""

from __future__ import annotations

import asyncio
import threading
from collections import defaultdict


class Notifier:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.waiters: defaultdict[str, set[tuple[asyncio.AbstractEventLoop, asyncio.Event]]] = (
            defaultdict(set)
        )

    def subscribe(self, job_id: str) -> asyncio.Event:
        event = asyncio.Event()
        with self.lock:
            self.waiters[job_id].add((asyncio.get_running_loop(), event))
        return event

    def unsubscribe(self, job_id: str, event: asyncio.Event) -> None:
        with self.lock:
            entries = self.waiters.get(job_id)
            if entries is None:
                return
            for entry in [e for e in entries if e[1] is event]:
                entries.discard(entry)
            if not entries:
                del self.waiters[job_id]

    def notify(self, job_id: str) -> None:
        with self.lock:
            entries = list(self.waiters.get(job_id, ()))
        for loop, event in entries:
            try:
                loop.call_soon_threadsafe(event.set)
            except RuntimeError:  # that loop has closed
                pass

    async def wait(self, job_id: str, event: asyncio.Event, timeout: float) -> None:
        try:
            await asyncio.wait_for(event.wait(), timeout)
        except TimeoutError:
            pass
        event.clear()
