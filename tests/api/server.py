"""Test helpers around a real ``texgen serve`` subprocess."""

from __future__ import annotations

import time
from typing import Any

import httpx

from testing.launch import Server, alive, free_port

__all__ = ["Server", "alive", "free_port", "wait_for", "wait_terminal"]


def wait_for(cond: Any, timeout: float = 30.0, every: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {cond}")


def wait_terminal(client: httpx.Client, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
    def done() -> dict[str, Any] | None:
        job: dict[str, Any] = client.get(f"/v1/jobs/{job_id}").json()
        return job if job["status"] in ("succeeded", "failed", "cancelled") else None

    result: dict[str, Any] = wait_for(done, timeout)
    return result
