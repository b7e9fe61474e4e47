"""How an event stream of the distributed back-end wakes up: by polling the shared store
(the embedded back-end's ``notify`` wakes waiters in process)."""

from __future__ import annotations

import asyncio


class PollingNotifier:
    """The ``Notifier`` interface over a shared store: waiters poll (every 10 ms; a Redis
    read is ~0.1 ms on loopback)."""

    def subscribe(self, job_id: str) -> asyncio.Event:
        return asyncio.Event()

    def unsubscribe(self, job_id: str, event: asyncio.Event) -> None:
        pass

    def notify(self, job_id: str) -> None:
        pass

    async def wait(self, job_id: str, event: asyncio.Event, timeout: float) -> None:
        await asyncio.sleep(min(timeout, 0.01))
