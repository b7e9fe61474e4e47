"""The embedded back-end: N GL worker processes on this machine, supervised by one thread.

The supervisor thread owns every worker: it hands out queued jobs (claimed in the job store),
relays progress, enforces the time limit, replaces a worker that dies and decides the job's
fate: retried while attempts remain, then ``failed`` with the reason. All state that matters
is in the store, so a restarted API resumes where the last one stopped.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import shutil
import signal
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from multiprocessing.synchronize import Event as MPEvent
from typing import Any

from schemas.expect import renderer_key
from schemas.jobs import JobStatus, Worker, WorkerGL, WorkerState
from service.backend.embedded import worker
from service.backend.embedded.messages import (
    Broken,
    FromWorker,
    Progress,
    Ready,
    RunJob,
    Stop,
    WorkerStart,
)
from service.backend.embedded.store import JobStore
from service.backend.protocols import retry_or_fail
from service.backend.rows import JobRow
from service.core import logs
from service.core.memory import over_cap, over_message
from service.core.metrics import Metrics
from service.core.settings import Settings
from service.files.results import ResultStore
from service.jobs.attempt import cached_source
from service.jobs.outcome import settle
from service.jobs.retention import expire

log = logging.getLogger("texgen.pool")
SPAWN = mp.get_context("spawn")


@dataclass
class Slot:
    index: int
    cancel: MPEvent
    proc: BaseProcess | None = None
    conn: Connection | None = None
    state: WorkerState = "stopped"
    pid: int | None = None
    gl_renderer: str | None = None
    gl: dict[str, int] | None = None  # its GL's limits, as it reported them
    job: JobRow | None = None
    job_started: float = 0.0
    spawned_at: float = 0.0
    restarts: int = 0
    kill_reason: str | None = None
    cancel_at: float | None = None
    next_spawn: float = 0.0
    failures: int = 0
    last_error: str | None = None


def _signal_name(code: int | None) -> str:
    if code is None:
        return "unknown"
    if code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


class EmbeddedPool:
    """The ``JobQueue`` of ``texgen serve`` without a broker."""

    def __init__(
        self, settings: Settings, store: JobStore, metrics: Metrics, results: ResultStore
    ) -> None:
        self.settings = settings
        self.store = store
        self.results = results
        self.metrics = metrics
        self.slots = [Slot(i, SPAWN.Event()) for i in range(settings.workers)]
        self.lock = threading.RLock()
        self.stopping = threading.Event()
        self.draining = False
        self.thread: threading.Thread | None = None
        self.last_cleanup = 0.0
        self.wake_r, self.wake_w = SPAWN.Pipe(duplex=False)
        self.start_info = WorkerStart(
            parent_pid=os.getpid(), log_level=logging.getLevelName(logging.getLogger().level)
        )

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        scratch = self.settings.scratch_dir
        scratch.mkdir(parents=True, exist_ok=True)
        for stale in scratch.glob("*"):  # attempts cut short by a previous process
            shutil.rmtree(stale, ignore_errors=True)
        for job_id in self.store.recover(self.settings.max_attempts):
            logs.log(log, logging.WARNING, "job recovered after restart", job_id=job_id)
        for slot in self.slots:
            self._spawn(slot)
        self.thread = threading.Thread(target=self._run, name="texgen-supervisor", daemon=True)
        self.thread.start()

    def drain(self) -> None:
        """SIGTERM: take no new jobs, give running ones the grace period, then put what is
        still running back in the queue and stop every worker."""
        self.draining = True
        deadline = time.monotonic() + self.settings.drain_grace_s
        while time.monotonic() < deadline and any(s.job for s in self.slots):
            time.sleep(0.05)
        self.stopping.set()
        if self.thread is not None:
            self.thread.join(timeout=5)
        with self.lock:
            for slot in self.slots:
                if slot.job is not None:
                    self.store.requeue(slot.job.id, "the service stopped", refund=True)
                    slot.job = None
                self._stop(slot)

    def _spawn(self, slot: Slot) -> None:
        parent, child = SPAWN.Pipe()
        slot.cancel.clear()
        proc = SPAWN.Process(
            target=worker.main,
            args=(slot.index, child, slot.cancel, self.settings, self.start_info),
            name=f"texgen-worker-{slot.index}",
            daemon=True,
        )
        proc.start()
        child.close()
        slot.proc, slot.conn, slot.pid = proc, parent, proc.pid
        slot.state, slot.spawned_at, slot.kill_reason = "starting", time.monotonic(), None
        slot.gl_renderer = None

    def _stop(self, slot: Slot) -> None:
        if slot.proc is None:
            return
        if slot.conn is not None:
            try:
                slot.conn.send(Stop())
            except OSError:
                pass
        slot.proc.join(timeout=2)
        if slot.proc.is_alive():
            slot.proc.kill()
            slot.proc.join(timeout=2)
        if slot.conn is not None:
            slot.conn.close()
        slot.proc, slot.conn, slot.state = None, None, "stopped"

    # ------------------------------------------------------------------ API side

    def cancel(self, job_id: str) -> None:
        with self.lock:
            for slot in self.slots:
                if slot.job is not None and slot.job.id == job_id:
                    slot.cancel.set()
                    slot.cancel_at = time.monotonic()

    def enqueue(self, job_id: str) -> None:
        """A job was queued (it is in the store): dispatch now rather than at the next tick."""
        self.wake()

    def wake(self) -> None:
        try:
            self.wake_w.send_bytes(b"!")
        except OSError:
            pass

    def ready(self) -> bool:
        return any(s.state in ("idle", "busy") for s in self.slots)

    def workers(self) -> list[Worker]:
        with self.lock:
            return [
                Worker(
                    index=s.index,
                    pid=s.pid,
                    state=s.state,
                    gl_renderer=s.gl_renderer,
                    renderer_key=renderer_key(s.gl_renderer),
                    job=s.job.id if s.job else None,
                    restarts=s.restarts,
                    error=s.last_error,
                    gl_limits=WorkerGL(**s.gl) if s.gl else None,
                )
                for s in self.slots
            ]

    def depth(self) -> int:
        return self.store.queued()

    def gl_limits(self) -> dict[str, int] | None:
        """The smallest of each GL limit over the workers that reported (None: none yet)."""
        with self.lock:
            got = [s.gl for s in self.slots if s.gl]
        return {k: min(g[k] for g in got) for k in got[0]} if got else None

    # ------------------------------------------------------------------ supervisor

    def _run(self) -> None:
        while not self.stopping.is_set():
            try:
                self._step()
            except Exception:  # the supervisor must not die; log and go on
                log.exception("supervisor step failed")
                time.sleep(0.2)

    def _step(self) -> None:
        conns: dict[Any, Slot] = {s.conn: s for s in self.slots if s.conn is not None}
        sentinels = {s.proc.sentinel: s for s in self.slots if s.proc is not None}
        ready = wait([*conns, *sentinels, self.wake_r], timeout=0.1)
        if self.wake_r in ready:
            while self.wake_r.poll():
                self.wake_r.recv_bytes()
        with self.lock:
            for obj in ready:
                slot = conns.get(obj)
                if slot is not None:
                    self._read(slot)
            now = time.monotonic()
            for slot in self.slots:
                if slot.proc is not None and not slot.proc.is_alive():
                    self._read(slot)  # whatever it said before dying
                    self._died(slot)
                elif slot.proc is None and slot.state != "stopped" and now >= slot.next_spawn:
                    self._spawn(slot)
                self._enforce(slot, now)
            if not self.draining:
                self._dispatch()
        if time.monotonic() - self.last_cleanup > self.settings.cleanup_interval_s:
            self.last_cleanup = time.monotonic()
            self.cleanup()

    def _read(self, slot: Slot) -> None:
        conn = slot.conn
        while conn is not None:
            try:
                if not conn.poll():
                    return
                msg = conn.recv()
            except (EOFError, OSError):
                return
            self._message(slot, msg)

    def _message(self, slot: Slot, msg: FromWorker) -> None:
        if isinstance(msg, Ready):
            slot.state, slot.pid, slot.gl_renderer = "idle", msg.pid, msg.gl_renderer
            slot.gl = msg.gl_limits or None
            slot.failures, slot.last_error = 0, None
            return
        if isinstance(msg, Broken):
            slot.last_error = msg.error
            logs.log(log, logging.ERROR, "worker cannot start", worker=slot.index, error=msg.error)
            return
        job = slot.job
        if job is None or msg.job_id != job.id:
            return
        if isinstance(msg, Progress):
            self.store.progress(job.id, msg.done, msg.total)
            return
        status = JobStatus(msg.status)
        if status == JobStatus.queued:  # the store failed under the attempt (DESIGN §20)
            reason = (msg.error or {}).get("message", "the store failed")
            kind = (msg.error or {}).get("kind", "store")  # store, or storage: a full disk
            attempts = (self.store.get(job.id) or job).attempts
            if retry_or_fail(
                self.store, job.id, attempts, self.settings.max_attempts, kind=kind,
                reason=reason,
            ):  # fmt: skip
                self.metrics.job_finished("failed")
            logs.log(log, logging.WARNING, "job retried", job_id=job.id, reason=reason)
            slot.job, slot.state, slot.cancel_at = None, "idle", None
            slot.cancel.clear()
            return
        settle(self.store, self.results, job.id, status, report=msg.report, error=msg.error)
        if status == JobStatus.succeeded:
            queued = (job.started_at - job.created_at) if job.started_at else None
            self.metrics.observe_report(msg.report or {}, queued_s=queued)
        kind = {"succeeded": "done"}.get(msg.status, msg.status)
        detail = {"error": msg.error} if status == JobStatus.failed else {}
        logs.log(log, logging.INFO, "job " + kind, job_id=job.id, worker=slot.index, **detail)
        self.metrics.job_finished(kind)
        slot.job, slot.state, slot.cancel_at = None, "idle", None
        slot.cancel.clear()

    def _died(self, slot: Slot) -> None:
        assert slot.proc is not None
        code = slot.proc.exitcode
        reason = slot.kill_reason or f"the worker died ({_signal_name(code)})"
        logs.log(log, logging.WARNING, "worker died", worker=slot.index, reason=reason)
        if slot.conn is not None:
            slot.conn.close()
        was_starting = slot.state == "starting"
        slot.proc, slot.conn, slot.pid, slot.state = None, None, None, "dead"
        slot.restarts += 1
        self.metrics.worker_restarts.inc()
        if was_starting:  # back off when workers cannot start (no EGL, say)
            slot.failures += 1
            slot.next_spawn = time.monotonic() + min(30.0, 0.5 * 2**slot.failures)
        else:
            slot.next_spawn = time.monotonic()
        job, slot.job, slot.cancel_at = slot.job, None, None
        if job is None:
            return
        current = self.store.get(job.id)
        if current is None or current.status.terminal:
            return
        if current.cancel_requested:
            self.store.finish(job.id, JobStatus.cancelled)
            return
        if slot.kill_reason and "memory cap" in slot.kill_reason:  # not retried (DESIGN §28)
            self.store.finish(job.id, JobStatus.failed, error={"kind": "memory", "message": reason})
            self.metrics.job_finished("failed")
            return
        kind = "timeout" if slot.kill_reason and "time limit" in slot.kill_reason else "crashed"
        max_attempts = self.settings.max_attempts
        if retry_or_fail(
            self.store, job.id, current.attempts, max_attempts, kind=kind, reason=reason
        ):
            self.metrics.job_finished("failed")

    def _enforce(self, slot: Slot, now: float) -> None:
        if slot.proc is None:
            return
        cap = self.settings.worker_memory_mb
        rss = over_cap(slot.proc.pid, cap) if slot.job is not None and slot.proc.pid else None
        if rss is not None and cap is not None:
            slot.kill_reason = over_message(cap, rss)
            slot.proc.kill()
        elif slot.job is not None and now - slot.job_started > self.settings.time_limit_s:
            slot.kill_reason = f"over the time limit of {self.settings.time_limit_s:g} s"
            slot.proc.kill()
        elif slot.cancel_at is not None and now - slot.cancel_at > self.settings.cancel_grace_s:
            slot.kill_reason = "cancelled, and did not stop in time"
            slot.proc.kill()
        elif slot.state == "starting" and now - slot.spawned_at > self.settings.worker_start_s:
            slot.kill_reason = "did not start in time"
            slot.proc.kill()

    def _dispatch(self) -> None:
        room = self.store.room
        if room is not None and room.short() is not None:  # a full disk: jobs wait (§28)
            return
        for slot in self.slots:
            if slot.state != "idle" or slot.conn is None:
                continue
            job = self.store.claim_next(slot.index, self.settings.quota_running_jobs)
            if job is None:
                return
            slot.cancel.clear()
            slot.job, slot.state, slot.job_started = job, "busy", time.monotonic()
            fault = job.fault if self.settings.fault_injection else None
            try:
                cached = cached_source(self.store, job)
                slot.conn.send(RunJob(job.id, job.scene, job.attempts, fault, cached))
            except OSError:
                pass  # the worker is dying; _died re-queues the job
            logs.log(
                log,
                logging.INFO,
                "job started",
                job_id=job.id,
                worker=slot.index,
                attempt=job.attempts,
            )

    def cleanup(self) -> None:
        """Delete jobs (and their results) finished longer ago than the retention period."""
        expire(self.store, self.results, self.settings.retention_s, self.settings.stale_s())
