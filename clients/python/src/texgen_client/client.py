"""``Client``: the service's API for a pipeline, with patience (see ``_policy``)."""

from __future__ import annotations

import contextlib
import hashlib
import os
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable

import httpx

from texgen_client import _base, _policy
from texgen_client._base import Scene, Vary, checked, job_id, new_key
from texgen_client._files import etag_digest, local_name, sha256_of
from texgen_client._sse import Parser
from texgen_client.errors import (
    JobFailedError,
    ProblemError,
    TexgenError,
    WaitTimeoutError,
    problem_error,
)
from texgen_client.models import (
    Asset,
    BatchResult,
    Download,
    Event,
    Job,
    JobPage,
    Progress,
    Sweep,
)

OnProgress = Callable[[Job, Event], None]
STREAM_FAILURES = 3  # broken or buffered streams in a row before ``wait`` polls instead


class Jobs:
    """``client.jobs``: listing."""

    def __init__(self, client: Client) -> None:
        self._client = client

    def page(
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
        return JobPage.from_dict(self._client._call("GET", "/v1/jobs", params=params).json())

    def list(
        self,
        *,
        limit: int = 50,
        status: str | None = None,
        label: str | tuple[str, str] | None = None,
    ) -> Iterator[Job]:
        """Every job of the caller's (newest first), ``limit`` a page, every page."""
        cursor: str | None = None
        while True:
            page = self.page(limit=limit, status=status, label=label, cursor=cursor)
            yield from page.items
            if not page.next_cursor:
                return
            cursor = page.next_cursor


class Client:
    """A client of one Texgen service. ``key`` (default ``TEXGEN_KEY``) goes to that
    service's origin only — never to a presigned download URL elsewhere.

    ``timeout``: seconds for one request; ``patience``: how long 429 / 503 answers are
    waited out before they are raised; ``connect_retries``: tries after a connection
    error. Thread-safe: one client may serve many threads (a ``batch`` does)."""

    def __init__(
        self,
        base_url: str | None = None,
        key: str | None = None,
        *,
        timeout: float = 30.0,
        patience: float = 300.0,
        connect_retries: int = 4,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self.config = _base.Config(base_url, key, timeout, patience, connect_retries)
        self._http = httpx.Client(
            base_url=self.config.base_url,
            headers=self.config.headers(),
            timeout=timeout,
            transport=transport,
        )
        self._gate = _policy.Gate()
        self.jobs = Jobs(self)

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the request loop ---------------------------------------------------------------

    def _send(
        self,
        method: str,
        url: str,
        *,
        stream: bool = False,
        idempotency_key: str | None = None,
        **kw: Any,
    ) -> httpx.Response:
        """One call with patience. A POST carries ``idempotency_key`` on every try; without
        one it is tried once."""
        headers = dict(kw.pop("headers", None) or {})
        if idempotency_key is not None:
            headers["idempotency-key"] = idempotency_key
        retryable = method != "POST" or idempotency_key is not None
        start, tries = time.monotonic(), 0
        while True:
            self._gate.wait()
            request = self._http.build_request(method, url, headers=headers, **kw)
            try:
                response = self._http.send(request, stream=stream)
            except httpx.TransportError:
                tries += 1
                if not retryable or tries > self.config.connect_retries:
                    raise
                time.sleep(_policy.backoff(tries))
                continue
            if not retryable or response.status_code not in _policy.RETRY_STATUSES:
                return response
            delay = _policy.header_delay(response.headers)
            if delay is None or time.monotonic() - start + delay > self.config.patience:
                return response  # a quota with no end in sight, or out of patience
            response.close()
            if response.status_code == 429:
                self._gate.hold(delay)  # the key's budget: every worker of this client waits
            time.sleep(_policy.spread(delay))

    def _call(self, method: str, url: str, **kw: Any) -> httpx.Response:
        return checked(self._send(method, url, **kw))

    # -- jobs ---------------------------------------------------------------------------

    def submit(
        self,
        scene: Scene,
        *,
        labels: dict[str, str] | None = None,
        idempotency_key: str | None = None,
        cache: bool = True,
    ) -> Job:
        """Validate and queue ``scene`` (a mapping, JSON text, or a path): the job, queued
        — or already succeeded when an identical scene of yours had (``cached_from``)."""
        r = self._call(
            "POST",
            "/v1/jobs",
            content=_base.scene_bytes(scene, labels),
            headers={"content-type": "application/json"},
            params={} if cache else {"cache": "false"},
            idempotency_key=idempotency_key or new_key(),
        )
        return Job.from_dict(r.json())

    def get(self, job: Job | str) -> Job:
        return Job.from_dict(self._call("GET", f"/v1/jobs/{job_id(job)}").json())

    def ready(self) -> dict[str, Any]:
        """``/readyz`` as it answers, ready (200) or not (503): ``ready`` and the workers,
        each with its ``renderer_key`` (``llvmpipe``, ``nvidia``, …)."""
        r = self._send("GET", "/readyz")
        if r.status_code not in (200, 503):
            raise problem_error(r)
        body: dict[str, Any] = r.json()
        return body

    def cancel(self, job: Job | str) -> Job:
        r = self._call("POST", f"/v1/jobs/{job_id(job)}/cancel", idempotency_key=new_key())
        return Job.from_dict(r.json())

    def delete(self, job: Job | str) -> None:
        self._call("DELETE", f"/v1/jobs/{job_id(job)}")

    def events(
        self, job: Job | str, *, last_event_id: str | None = None, read_s: float = 30
    ) -> Iterator[Event]:
        """The job's Server-Sent Events from after ``last_event_id`` until the stream ends
        (it ends after the final state). Raises ``TexgenError`` when the answer is not an
        event stream (a proxy in the way)."""
        headers = {"accept": "text/event-stream"}
        if last_event_id is not None:
            headers["last-event-id"] = last_event_id
        timeout = httpx.Timeout(self.config.timeout, read=read_s)
        url = f"/v1/jobs/{job_id(job)}/events"
        r = self._send("GET", url, stream=True, headers=headers, timeout=timeout)
        try:
            if r.status_code >= 400:
                r.read()
                raise problem_error(r)
            if not r.headers.get("content-type", "").startswith("text/event-stream"):
                raise TexgenError(f"{url} answered {r.headers.get('content-type')}, not events")
            parser = Parser()
            for line in r.iter_lines():
                event = parser.feed(line)
                if event is not None:
                    yield event
        finally:
            r.close()

    def wait(
        self,
        job: Job | str,
        *,
        timeout: float | None = None,
        on_progress: OnProgress | None = None,
        poll_s: float = 1.0,
    ) -> Job:
        """The job's final state, followed over Server-Sent Events (resumed with
        ``Last-Event-ID`` when a stream breaks; polled where streams keep breaking, as
        behind a proxy that buffers them). ``on_progress(job, event)`` is called on every
        event. Raises ``WaitTimeoutError`` after ``timeout`` seconds."""
        ident = job_id(job)
        current = job if isinstance(job, Job) else self.get(ident)
        deadline = None if timeout is None else time.monotonic() + timeout
        last: str | None = None
        failures = 0
        while not current.done:
            left = _left(deadline, ident, timeout)
            if failures >= STREAM_FAILURES:
                time.sleep(min(poll_s, left))
                current = self._poll(current, on_progress)
                continue
            got = ended = False
            try:
                for event in self.events(ident, last_event_id=last, read_s=min(left, 30)):
                    last, got = event.id or last, True
                    current = _progressed(current, event)
                    if on_progress is not None:
                        on_progress(current, event)
                    if event.event in ("succeeded", "failed", "cancelled"):
                        ended = True
                        break
                    _left(deadline, ident, timeout)  # events keep coming, but the wait is over
            except httpx.ReadTimeout:
                _left(deadline, ident, timeout)  # the wait ran out while the stream was quiet
            except (httpx.TransportError, TexgenError) as exc:
                if isinstance(exc, ProblemError) and exc.status < 500:
                    raise  # no such job, no key: a 502 or 504 is a proxy's, and counts below
            failures = 0 if got else failures + 1  # a stream that brings nothing is broken
            if got and not ended:
                continue  # the stream broke after some events: resume after the last one
            current = self.get(ident)
        return current

    def _poll(self, job: Job, on_progress: OnProgress | None) -> Job:
        now = self.get(job.id)
        if on_progress is not None and (now.status, now.progress) != (job.status, job.progress):
            on_progress(now, Event(now.status, {"frames_done": now.progress.frames_done}, None))
        return now

    # -- files ----------------------------------------------------------------------------

    def download(self, job: Job | str, directory: str | Path) -> Download:
        """Every output the job links, streamed into ``directory`` (frames named
        ``frame_0000.png`` …); a file whose local sha256 is the server's ETag is skipped
        (not fetched). Raises ``JobFailedError`` for a job that failed or was cancelled."""
        current = job if isinstance(job, Job) and job.status == "succeeded" else self.get(job)
        if current.status in ("failed", "cancelled"):
            raise JobFailedError(current)
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        written: list[Path] = []
        skipped: list[Path] = []
        for url in current.links.outputs():
            path = out / local_name(url)
            if self._fetch(url, path):
                written.append(path)
            else:
                skipped.append(path)
        return Download(written, skipped)

    def _fetch(self, url: str, path: Path) -> bool:
        """``url`` into ``path``; False when the local copy is current (a 304)."""
        headers = {"if-none-match": f'"{sha256_of(path)}"'} if path.is_file() else {}
        with contextlib.ExitStack() as stack:
            r = self._send("GET", url, stream=True, headers=headers)
            stack.callback(r.close)
            for _ in range(5):
                if not r.has_redirect_location:
                    break
                target = r.url.join(r.headers["location"])
                if self.config.same_origin(target):
                    r = self._send("GET", str(target), stream=True, headers=headers)
                else:  # a presigned URL: its signature is the credential, never our key
                    bare = stack.enter_context(httpx.Client(timeout=self.config.timeout))
                    r = bare.send(httpx.Request("GET", target), stream=True)
                stack.callback(r.close)
            if r.status_code == 304:
                return False
            if r.status_code >= 300:
                r.read()
                raise problem_error(r)
            _write(r.iter_bytes(), path, etag_digest(r.headers.get("etag")))
        return True

    def upload(self, path: str | Path, *, format: str | None = None) -> str:
        """Upload a mesh or image file once: its sha256 first, and no upload when the
        tenant already has those bytes. Returns the asset id (the sha256) for
        ``{"asset": id}`` in a scene."""
        path = Path(path)
        digest = sha256_of(path)
        r = self._send("GET", f"/v1/assets/{digest}", stream=True)
        if r.status_code not in (200, 404):
            r.read()
            raise problem_error(r)
        r.close()  # the status is the answer: the bytes are not wanted
        if r.status_code == 200:
            return digest
        r = self._call(
            "POST",
            "/v1/assets",
            content=path.read_bytes(),
            headers={"content-type": "application/octet-stream"},
            params=_base.upload_params(path, format),
            idempotency_key=new_key(),  # content-addressed: a retry stores nothing twice
        )
        return Asset.from_dict(r.json()).id

    # -- renders, coordinates, sweeps -------------------------------------------------------

    def render(
        self,
        scene: Scene,
        *,
        format: str = "png",
        idempotency_key: str | None = None,
        timeout: float | None = None,
    ) -> bytes:
        """Frame 0 of ``scene`` as PNG (or ``format="exr"``) bytes; when the service's wait
        runs out (202), the job is waited for and its frame fetched."""
        media = "image/png" if format == "png" else "image/x-exr"
        r = self._call(
            "POST",
            "/v1/render",
            content=_base.scene_bytes(scene),
            headers={"content-type": "application/json", "accept": media},
            idempotency_key=idempotency_key or new_key(),
        )
        if r.status_code == 200:
            return r.content
        final = self.wait(Job.from_dict(r.json()), timeout=timeout)
        if final.status != "succeeded":
            raise JobFailedError(final)
        return self._call("GET", final.links.frames[0]).content

    def texcoords(self, scene: Scene, *, format: str = "npz") -> bytes | dict[str, Any]:
        """The texture coordinates only (no GL on the service): npz bytes, or with
        ``format="json"`` the parsed texcoords document."""
        accept = "application/json" if format == "json" else "application/x-npz"
        r = self._call(
            "POST",
            "/v1/texcoords",
            content=_base.scene_bytes(scene),
            headers={"content-type": "application/json", "accept": accept},
            idempotency_key=new_key(),  # nothing is made: any retry is safe
        )
        return r.json() if format == "json" else r.content

    def sweep(self, scene: Scene, vary: Vary, *, idempotency_key: str | None = None) -> Sweep:
        """One job per combination of values at JSON pointers (``{"/pointer": [values]}``
        or ``[{"pointer", "values"}]``)."""
        r = self._call(
            "POST",
            "/v1/sweeps",
            content=_base.sweep_body(scene, vary),
            headers={"content-type": "application/json"},
            idempotency_key=idempotency_key or new_key(),
        )
        return Sweep.from_dict(r.json())

    def get_sweep(self, sweep: Sweep | str) -> Sweep:
        ident = sweep.id if isinstance(sweep, Sweep) else job_id(sweep)
        return Sweep.from_dict(self._call("GET", f"/v1/sweeps/{ident}").json())

    # -- batches ----------------------------------------------------------------------------

    def batch(
        self,
        scenes: Iterable[Scene],
        *,
        concurrency: int = 4,
        timeout: float | None = None,
        labels: dict[str, str] | None = None,
    ) -> Iterator[BatchResult]:
        """Submit and wait for every scene, ``concurrency`` at a time, yielding a
        ``BatchResult`` as each finishes (not in input order). A refused scene or a failed
        job is a result with its ``error``, never an exception; the workers share this
        client's rate-limit budget."""
        pending = iter(_base.cells(scenes))
        running: set[Future[BatchResult]] = set()
        with ThreadPoolExecutor(max_workers=max(1, concurrency)) as pool:
            for cell in pending:
                running.add(pool.submit(self._one, cell, timeout, labels))
                if len(running) >= concurrency:
                    break
            while running:
                done, running = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
                    nxt = next(pending, None)
                    if nxt is not None:
                        running.add(pool.submit(self._one, nxt, timeout, labels))

    def _one(
        self, cell: tuple[int, Scene], timeout: float | None, labels: dict[str, str] | None
    ) -> BatchResult:
        index, scene = cell
        job: Job | None = None
        try:
            job = self.submit(scene, labels=labels)
            job = self.wait(job, timeout=timeout)
        except Exception as exc:  # a refusal, a time-out, a lost connection: a result
            return BatchResult(index, job, exc)
        return BatchResult(index, job, None if job.status == "succeeded" else JobFailedError(job))


def _left(deadline: float | None, ident: str, timeout: float | None) -> float:
    if deadline is None:
        return 30.0
    left = deadline - time.monotonic()
    if left <= 0:
        raise WaitTimeoutError(ident, timeout or 0)
    return left


def _progressed(job: Job, event: Event) -> Job:
    """``job`` with what ``event`` says changed (status, frames done)."""
    from dataclasses import replace

    status = event.data.get("status")
    frames = event.data.get("frames_done")
    progress = job.progress
    if isinstance(frames, int):
        progress = Progress(frames, int(event.data.get("frames_total", progress.frames_total)))
    new_status = status if isinstance(status, str) else job.status
    return replace(job, status=new_status, progress=progress)


def _write(chunks: Iterable[bytes], path: Path, expect: str | None) -> None:
    """The bytes into ``path`` atomically (a ``.part`` file renamed), checked against the
    ETag's sha256 when there is one."""
    part = path.with_name(path.name + ".part")
    digest = hashlib.sha256()
    with part.open("wb") as f:
        for chunk in chunks:
            digest.update(chunk)
            f.write(chunk)
    if expect is not None and digest.hexdigest() != expect:
        part.unlink()
        raise TexgenError(f"{path.name}: sha256 {digest.hexdigest()} is not its ETag {expect}")
    os.replace(part, path)
