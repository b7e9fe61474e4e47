"""``AsyncClient``: the same calls as ``Client``, awaitable (one event loop, no threads)."""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import os
import time
from collections.abc import AsyncIterator, Awaitable, Iterable
from pathlib import Path
from typing import (
    Any,
    Callable,
    Union,
)

import httpx

from texgen_client import _base, _policy
from texgen_client._base import Scene, Vary, checked, job_id, new_key
from texgen_client._files import etag_digest, local_name, sha256_of
from texgen_client._sse import Parser
from texgen_client.client import STREAM_FAILURES, _progressed
from texgen_client.errors import (
    JobFailedError,
    ProblemError,
    TexgenError,
    WaitTimeoutError,
    problem_error,
)
from texgen_client.models import Asset, BatchResult, Download, Event, Job, JobPage, Sweep

OnProgress = Callable[[Job, Event], Union[Awaitable[None], None]]


class AsyncJobs:
    def __init__(self, client: AsyncClient) -> None:
        self._client = client

    async def page(
        self,
        *,
        limit: int = 50,
        status: str | None = None,
        label: str | tuple[str, str] | None = None,
        cursor: str | None = None,
    ) -> JobPage:
        params = _base.list_params(limit, status, label)
        if cursor is not None:
            params["cursor"] = cursor
        r = await self._client._call("GET", "/v1/jobs", params=params)
        return JobPage.from_dict(r.json())

    async def list(
        self,
        *,
        limit: int = 50,
        status: str | None = None,
        label: str | tuple[str, str] | None = None,
    ) -> AsyncIterator[Job]:
        """Every job of the caller's (newest first), ``limit`` a page, every page."""
        cursor: str | None = None
        while True:
            page = await self.page(limit=limit, status=status, label=label, cursor=cursor)
            for job in page.items:
                yield job
            if not page.next_cursor:
                return
            cursor = page.next_cursor


class AsyncClient:
    """``Client``'s calls as coroutines (see ``Client`` for each one's contract)."""

    def __init__(
        self,
        base_url: str | None = None,
        key: str | None = None,
        *,
        timeout: float = 30.0,
        patience: float = 300.0,
        connect_retries: int = 4,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        self.config = _base.Config(base_url, key, timeout, patience, connect_retries)
        self._http = httpx.AsyncClient(
            base_url=self.config.base_url,
            headers=self.config.headers(),
            timeout=timeout,
            transport=transport,
        )
        self._gate = _policy.Gate()
        self.jobs = AsyncJobs(self)

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def _send(
        self,
        method: str,
        url: str,
        *,
        stream: bool = False,
        idempotency_key: str | None = None,
        **kw: Any,
    ) -> httpx.Response:
        headers = dict(kw.pop("headers", None) or {})
        if idempotency_key is not None:
            headers["idempotency-key"] = idempotency_key
        retryable = method != "POST" or idempotency_key is not None
        start, tries = time.monotonic(), 0
        while True:
            await self._gate.wait_async()
            request = self._http.build_request(method, url, headers=headers, **kw)
            try:
                response = await self._http.send(request, stream=stream)
            except httpx.TransportError:
                tries += 1
                if not retryable or tries > self.config.connect_retries:
                    raise
                await asyncio.sleep(_policy.backoff(tries))
                continue
            if not retryable or response.status_code not in _policy.RETRY_STATUSES:
                return response
            delay = _policy.header_delay(response.headers)
            if delay is None or time.monotonic() - start + delay > self.config.patience:
                return response
            await response.aclose()
            if response.status_code == 429:
                self._gate.hold(delay)
            await asyncio.sleep(_policy.spread(delay))

    async def _call(self, method: str, url: str, **kw: Any) -> httpx.Response:
        response = await self._send(method, url, **kw)
        if kw.get("stream") and response.status_code >= 400:
            await response.aread()
        return checked(response)

    async def submit(
        self,
        scene: Scene,
        *,
        labels: dict[str, str] | None = None,
        idempotency_key: str | None = None,
        cache: bool = True,
    ) -> Job:
        r = await self._call(
            "POST",
            "/v1/jobs",
            content=_base.scene_bytes(scene, labels),
            headers={"content-type": "application/json"},
            params={} if cache else {"cache": "false"},
            idempotency_key=idempotency_key or new_key(),
        )
        return Job.from_dict(r.json())

    async def get(self, job: Job | str) -> Job:
        return Job.from_dict((await self._call("GET", f"/v1/jobs/{job_id(job)}")).json())

    async def ready(self) -> dict[str, Any]:
        """``/readyz`` as it answers, ready (200) or not (503): ``ready`` and the workers,
        each with its ``renderer_key`` (``llvmpipe``, ``nvidia``, …)."""
        r = await self._send("GET", "/readyz")
        if r.status_code not in (200, 503):
            raise problem_error(r)
        body: dict[str, Any] = r.json()
        return body

    async def cancel(self, job: Job | str) -> Job:
        url = f"/v1/jobs/{job_id(job)}/cancel"
        return Job.from_dict((await self._call("POST", url, idempotency_key=new_key())).json())

    async def delete(self, job: Job | str) -> None:
        await self._call("DELETE", f"/v1/jobs/{job_id(job)}")

    async def events(
        self, job: Job | str, *, last_event_id: str | None = None, read_s: float = 30
    ) -> AsyncIterator[Event]:
        headers = {"accept": "text/event-stream"}
        if last_event_id is not None:
            headers["last-event-id"] = last_event_id
        timeout = httpx.Timeout(self.config.timeout, read=read_s)
        url = f"/v1/jobs/{job_id(job)}/events"
        r = await self._call("GET", url, stream=True, headers=headers, timeout=timeout)
        try:
            if not r.headers.get("content-type", "").startswith("text/event-stream"):
                raise TexgenError(f"{url} answered {r.headers.get('content-type')}, not events")
            parser = Parser()
            async for line in r.aiter_lines():
                event = parser.feed(line)
                if event is not None:
                    yield event
        finally:
            await r.aclose()

    async def wait(
        self,
        job: Job | str,
        *,
        timeout: float | None = None,
        on_progress: OnProgress | None = None,
        poll_s: float = 1.0,
    ) -> Job:
        ident = job_id(job)
        current = job if isinstance(job, Job) else await self.get(ident)
        deadline = None if timeout is None else time.monotonic() + timeout

        def left() -> float:
            if deadline is None:
                return 30.0
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise WaitTimeoutError(ident, timeout or 0)
            return remaining

        last: str | None = None
        failures = 0
        while not current.done:
            budget = left()
            if failures >= STREAM_FAILURES:
                await asyncio.sleep(min(poll_s, budget))
                current = await self._poll(current, on_progress)
                continue
            got = ended = False
            try:
                async for event in self.events(ident, last_event_id=last, read_s=min(budget, 30)):
                    last, got = event.id or last, True
                    current = _progressed(current, event)
                    await _notify(on_progress, current, event)
                    if event.event in ("succeeded", "failed", "cancelled"):
                        ended = True
                        break
                    left()  # events keep coming, but the wait is over
            except httpx.ReadTimeout:
                left()
            except (httpx.TransportError, TexgenError) as exc:
                if isinstance(exc, ProblemError) and exc.status < 500:
                    raise  # no such job, no key: a 502 or 504 is a proxy's, and counts below
            failures = 0 if got else failures + 1
            if got and not ended:
                continue  # the stream broke after some events: resume after the last one
            current = await self.get(ident)
        return current

    async def _poll(self, job: Job, on_progress: OnProgress | None) -> Job:
        now = await self.get(job.id)
        if (now.status, now.progress) != (job.status, job.progress):
            event = Event(now.status, {"frames_done": now.progress.frames_done}, None)
            await _notify(on_progress, now, event)
        return now

    async def download(self, job: Job | str, directory: str | Path) -> Download:
        current = job if isinstance(job, Job) and job.status == "succeeded" else None
        current = current or await self.get(job)
        if current.status in ("failed", "cancelled"):
            raise JobFailedError(current)
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        written: list[Path] = []
        skipped: list[Path] = []
        for url in current.links.outputs():
            path = out / local_name(url)
            (written if await self._fetch(url, path) else skipped).append(path)
        return Download(written, skipped)

    async def _fetch(self, url: str, path: Path) -> bool:
        headers = {"if-none-match": f'"{sha256_of(path)}"'} if path.is_file() else {}
        async with contextlib.AsyncExitStack() as stack:
            r = await self._send("GET", url, stream=True, headers=headers)
            stack.push_async_callback(r.aclose)
            for _ in range(5):
                if not r.has_redirect_location:
                    break
                target = r.url.join(r.headers["location"])
                if self.config.same_origin(target):
                    r = await self._send("GET", str(target), stream=True, headers=headers)
                else:  # a presigned URL: its signature is the credential, never our key
                    bare = httpx.AsyncClient(timeout=self.config.timeout)
                    stack.push_async_callback(bare.aclose)
                    r = await bare.send(httpx.Request("GET", target), stream=True)
                stack.push_async_callback(r.aclose)
            if r.status_code == 304:
                return False
            if r.status_code >= 300:
                await r.aread()
                raise problem_error(r)
            part = path.with_name(path.name + ".part")
            digest = hashlib.sha256()
            with part.open("wb") as f:
                async for chunk in r.aiter_bytes():
                    digest.update(chunk)
                    f.write(chunk)
            expect = etag_digest(r.headers.get("etag"))
            if expect is not None and digest.hexdigest() != expect:
                part.unlink()
                raise TexgenError(f"{path.name}: sha256 is not its ETag {expect}")
            os.replace(part, path)
        return True

    async def upload(self, path: str | Path, *, format: str | None = None) -> str:
        path = Path(path)
        digest = sha256_of(path)
        r = await self._send("GET", f"/v1/assets/{digest}", stream=True)
        if r.status_code not in (200, 404):
            await r.aread()
            raise problem_error(r)
        await r.aclose()  # the status is the answer: the bytes are not wanted
        if r.status_code == 200:
            return digest
        r = await self._call(
            "POST",
            "/v1/assets",
            content=path.read_bytes(),
            headers={"content-type": "application/octet-stream"},
            params=_base.upload_params(path, format),
            idempotency_key=new_key(),
        )
        return Asset.from_dict(r.json()).id

    async def render(
        self,
        scene: Scene,
        *,
        format: str = "png",
        idempotency_key: str | None = None,
        timeout: float | None = None,
    ) -> bytes:
        media = "image/png" if format == "png" else "image/x-exr"
        r = await self._call(
            "POST",
            "/v1/render",
            content=_base.scene_bytes(scene),
            headers={"content-type": "application/json", "accept": media},
            idempotency_key=idempotency_key or new_key(),
        )
        if r.status_code == 200:
            return r.content
        final = await self.wait(Job.from_dict(r.json()), timeout=timeout)
        if final.status != "succeeded":
            raise JobFailedError(final)
        return (await self._call("GET", final.links.frames[0])).content

    async def texcoords(self, scene: Scene, *, format: str = "npz") -> bytes | dict[str, Any]:
        accept = "application/json" if format == "json" else "application/x-npz"
        r = await self._call(
            "POST",
            "/v1/texcoords",
            content=_base.scene_bytes(scene),
            headers={"content-type": "application/json", "accept": accept},
            idempotency_key=new_key(),
        )
        return r.json() if format == "json" else r.content

    async def sweep(self, scene: Scene, vary: Vary, *, idempotency_key: str | None = None) -> Sweep:
        r = await self._call(
            "POST",
            "/v1/sweeps",
            content=_base.sweep_body(scene, vary),
            headers={"content-type": "application/json"},
            idempotency_key=idempotency_key or new_key(),
        )
        return Sweep.from_dict(r.json())

    async def get_sweep(self, sweep: Sweep | str) -> Sweep:
        ident = sweep.id if isinstance(sweep, Sweep) else job_id(sweep)
        return Sweep.from_dict((await self._call("GET", f"/v1/sweeps/{ident}")).json())

    async def batch(
        self,
        scenes: Iterable[Scene],
        *,
        concurrency: int = 4,
        timeout: float | None = None,
        labels: dict[str, str] | None = None,
    ) -> AsyncIterator[BatchResult]:
        """``Client.batch``, as an async iterator of results as they finish."""
        pending = iter(_base.cells(scenes))
        running: set[asyncio.Task[BatchResult]] = set()

        def start() -> None:
            cell = next(pending, None)
            if cell is not None:
                running.add(asyncio.ensure_future(self._one(cell, timeout, labels)))

        for _ in range(max(1, concurrency)):
            start()
        try:
            while running:
                done, _ = await asyncio.wait(running, return_when=asyncio.FIRST_COMPLETED)
                for task in done:
                    running.discard(task)
                    start()
                    yield task.result()
        finally:
            for task in running:
                task.cancel()

    async def _one(
        self, cell: tuple[int, Scene], timeout: float | None, labels: dict[str, str] | None
    ) -> BatchResult:
        index, scene = cell
        job: Job | None = None
        try:
            job = await self.submit(scene, labels=labels)
            job = await self.wait(job, timeout=timeout)
        except Exception as exc:
            return BatchResult(index, job, exc)
        return BatchResult(index, job, None if job.status == "succeeded" else JobFailedError(job))


async def _notify(on_progress: OnProgress | None, job: Job, event: Event) -> None:
    if on_progress is None:
        return
    result = on_progress(job, event)
    if asyncio.iscoroutine(result):
        await result
