"""The distributed back-end's Celery app and its one task, the GL worker side: ``texgen worker
--broker redis://…`` runs GL workers anywhere; ``texgen serve --broker redis://…`` only
enqueues and reads state (``queue.CeleryQueue``, which sends the tasks defined here).

Texgen keeps its own job state (``RedisJobStore``): the broker counts no attempts, so every
delivery of a job first claims an attempt there, and a job whose attempts are used up fails
instead of looping. Delivery is at least once:

- ``task_acks_late`` + ``task_reject_on_worker_lost``: a worker child that dies (SIGKILL,
  segfault, the hard time limit) puts its job back at once; a whole worker that dies leaves it
  unacked, and Redis redelivers it after ``visibility_timeout`` (set above the hard limit).
- A duplicate run is harmless: results are a deterministic function of the scene, the
  first ``finish`` wins, a late one changes nothing.
- Each API process also reaps: a running job whose heartbeat (every 2 s from the task) is
  older than ``TEXGEN_LEASE_S`` is re-queued and sent again; a queued job that was never sent
  (the API died in between) is sent.
"""

from __future__ import annotations

import logging
import os
import socket
import tempfile
import threading
import time
import uuid
from pathlib import Path
from typing import Any

from celery import Celery, signals
from celery.exceptions import SoftTimeLimitExceeded

from schemas.jobs import JobStatus
from service.backend.distributed.store import RedisJobStore
from service.backend.protocols import retry_or_fail
from service.backend.rows import JobRow
from service.core import logs, memory
from service.core.settings import Settings
from service.files.assets import AssetStore
from service.files.results import ResultStore
from service.files.stores import Stores
from service.jobs.attempt import cached_source
from service.jobs.outcome import settle

log = logging.getLogger("texgen.celery")
QUEUE = "texgen"


def make_app(settings: Settings) -> Celery:
    assert settings.broker
    app = Celery("texgen", broker=settings.broker, backend=settings.broker)
    hard = settings.time_limit_s + 5.0
    app.conf.update(
        task_default_queue=QUEUE,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_soft_time_limit=settings.time_limit_s,
        task_time_limit=hard,
        broker_transport_options={"visibility_timeout": max(settings.visibility(), hard + 1)},
        result_backend_transport_options={"visibility_timeout": settings.visibility()},
        worker_proc_alive_timeout=60.0,
        broker_connection_retry_on_startup=True,
        task_serializer="json",
        result_serializer="json",
        accept_content=["json"],
        result_expires=3600,
        worker_hijack_root_logger=False,
        worker_cancel_long_running_tasks_on_connection_loss=False,
    )
    app.task(name="texgen.render", bind=True)(_render_task)
    return app


# --------------------------------------------------------------------------- the worker side

_state: dict[str, Any] = {}


def _settings() -> Settings:
    s = _state.get("settings")
    if s is None:
        s = _state["settings"] = Settings()
    return s


def _concurrency() -> int:
    return int(os.environ.get("TEXGEN_WORKER_CONCURRENCY", "1"))


def _stores() -> Stores:
    """This process's result and asset stores, made on first use (each prefork child makes
    its own: s3fs is not fork-safe)."""
    stores = _state.get("stores")
    if stores is None:
        stores = _state["stores"] = Stores.of(_settings())
    return stores


def _results() -> ResultStore:
    return _stores().results


def _assets() -> AssetStore:
    return _stores().assets


def _store() -> RedisJobStore:
    store = _state.get("store")
    if store is None:
        store = _state["store"] = RedisJobStore(_settings().broker or "")
    return store


@signals.worker_process_init.connect  # type: ignore[untyped-decorator]
def _child_start(**_: Any) -> None:
    """Each prefork child creates its own GL context (never the parent: a context made
    before the fork hangs the children)."""
    os.environ["LP_NUM_THREADS"] = str(_settings().threads_per_worker(_concurrency()))
    from renderer.gl.context import get_context, renderer_string

    ctx = get_context()
    _state["gl"] = renderer_string(ctx)
    if name := os.environ.get("TEXGEN_WORKER_NAME"):  # for /readyz's renderer_key (§25)
        _store().set_renderer(name, _state["gl"], 7 * 86400)
    logs.log(log, logging.INFO, "worker child ready", pid=os.getpid(), gl=_state["gl"])


def _heartbeat(store: RedisJobStore, job_id: str, stop: threading.Event) -> None:
    while not stop.wait(2.0):
        store.heartbeat(job_id)


def _render_task(self: Any, job_id: str) -> str:
    """One delivery of a ticket. Each queued job sends one ticket, but a ticket runs the job
    fair share picks (DESIGN §18: the oldest queued job of the tenant with the fewest running
    jobs), not necessarily its own: the broker's order is first come, first served. A ticket
    redelivered after its worker died finds the job it was running (``store.ticket_job``) and
    retries or fails that one, as before."""
    settings = _settings()
    store = _store()
    task_id = str(self.request.id or job_id)
    ran = store.ticket_job(task_id)
    row = store.get(ran) if ran else None
    mine = store.field(row.id, "task") in (task_id, None, "") if row is not None else False
    if row is not None and row.status == JobStatus.running and mine:
        # still this ticket's job (not requeued by the reaper and claimed by another)
        return _redelivered(self, store, settings, row, task_id)
    for _ in range(16):  # another worker may claim the pick first: pick again
        pick = store.next_fair()
        if pick is None:
            return "idle"
        picked = store.get(pick)
        # another worker may have claimed the pick since: what follows changes a job only
        # while it is still queued, never one that runs elsewhere (a sibling's attempt)
        if picked is not None and picked.cancel_requested:
            store.finish(pick, JobStatus.cancelled, only_queued=True)
            continue
        if picked is not None and _used_up(store, settings, picked, picked=True):
            continue  # requeued by the reaper after its last attempt: failed, not run again
        claimed = _claim(store, settings, pick, task_id, queued_only=True)
        if claimed is not None:
            return _run_claimed(self, store, settings, claimed)
    return "idle"


def _claim(
    store: RedisJobStore, settings: Settings, job_id: str, task_id: str, *, queued_only: bool
) -> JobRow | None:
    hostname = f"{socket.gethostname()}:{os.getpid()}"  # tests read the pid after the last ':'
    deadline = store.now() + settings.time_limit_s + 5.0
    claimed = store.claim(job_id, hostname, deadline, task=task_id, queued_only=queued_only)
    if claimed is not None:
        store.set_ticket_job(task_id, job_id, int(settings.visibility()) + 3600)
    return claimed


def _used_up(
    store: RedisJobStore, settings: Settings, row: JobRow, *, picked: bool = False
) -> bool:
    """Every attempt of ``row`` died (its worker, or over the time limit): failed, with the
    reason, instead of a run beyond the maximum. True when it was. ``picked``: ``row`` is a
    fair-share pick, read before this ticket claimed it: failed only if it is still queued
    (True either way — a pick another worker claimed meanwhile, attempts and all, is its own:
    failing it once killed a healthy job whose ticket had just claimed it)."""
    if picked and row.status != JobStatus.queued:
        return True  # claimed by another worker since the pick: its own now
    if row.attempts < settings.max_attempts:
        return False
    deadline = float(store.field(row.id, "deadline") or 0)
    timed_out = deadline and store.now() >= deadline - 1.0
    reason = (
        f"over the time limit of {settings.time_limit_s:g} s" if timed_out else "the worker died"
    )
    kind = "timeout" if timed_out else "crashed"
    if picked:
        error = {"kind": kind, "message": f"{reason} on each of {row.attempts} attempts"}
        store.finish(row.id, JobStatus.failed, error=error, only_queued=True)
        return True
    retry_or_fail(store, row.id, row.attempts, settings.max_attempts, kind=kind, reason=reason)
    return True


def _redelivered(
    task: Any, store: RedisJobStore, settings: Settings, row: JobRow, task_id: str
) -> str:
    """The ticket's worker died while it ran ``row``: fail it when every attempt died, else
    run it again."""
    if row.cancel_requested:
        store.finish(row.id, JobStatus.cancelled)
        return "cancelled"
    if _used_up(store, settings, row):
        return "failed"
    claimed = _claim(store, settings, row.id, task_id, queued_only=False)
    return "gone" if claimed is None else _run_claimed(task, store, settings, claimed)


def _run_claimed(task: Any, store: RedisJobStore, settings: Settings, claimed: JobRow) -> str:
    job_id = claimed.id
    token = logs.job_id.set(job_id)
    stop = threading.Event()
    beat = threading.Thread(target=_heartbeat, args=(store, job_id, stop), daemon=True)
    beat.start()
    cap = settings.worker_memory_mb  # DESIGN §28: this child is its own memory supervisor
    memory.watch_self(cap, lambda rss: _over_memory(store, job_id, cap or 0, rss), stop=stop)
    try:
        return _attempt(task, store, settings, claimed)
    finally:
        stop.set()
        logs.job_id.reset(token)
        if store.queued():  # a job held back by its tenant's running quota may go now
            send_ticket(task.app)


def _over_memory(store: RedisJobStore, job_id: str, cap: int, rss: int) -> None:
    """The child passed ``TEXGEN_WORKER_MEMORY_MB``: its job fails (kind ``memory``, not
    retried) and the child ends; Celery's pool starts another."""
    error = {"kind": "memory", "message": memory.over_message(cap, rss)}
    store.finish(job_id, JobStatus.failed, error=error)
    os._exit(1)


def _attempt(task: Any, store: RedisJobStore, settings: Settings, claimed: JobRow) -> str:
    """Run a claimed job's attempt and settle it; over the soft time limit, retry or fail."""
    from service.jobs.attempt import run_attempt

    job_id = claimed.id
    fault = claimed.fault if settings.fault_injection else None
    checked = {"at": 0.0, "cancel": False}

    def cancelled() -> bool:
        now = time.monotonic()
        if now - checked["at"] > 0.05:
            checked["at"] = now
            checked["cancel"] = store.field(job_id, "cancel_requested") == "1"
        return bool(checked["cancel"])

    def progress(done: int, total: int) -> None:
        store.progress(job_id, done, total)
        task.update_state(state="PROGRESS", meta={"frames_done": done, "frames_total": total})
        if fault is not None:
            from testing.faults import inject

            inject(fault, done)

    try:
        outcome = run_attempt(
            job_id,
            claimed.scene,
            Path(tempfile.mkdtemp(prefix=f"texgen-{job_id}-")),
            limits=settings.limits,
            png_compression=settings.png_compression,
            results=_results(),
            assets=_assets(),
            progress=progress,
            cancelled=cancelled,
            encode_threads=settings.encoders_per_worker(_concurrency()),
            reraise=(SoftTimeLimitExceeded,),
            cached=cached_source(store, claimed),
        )
    except SoftTimeLimitExceeded:
        reason = f"over the time limit of {settings.time_limit_s:g} s"
        return _retry(task, store, settings, claimed, kind="timeout", reason=reason)
    if outcome.status == JobStatus.queued:  # the store (or the disk) failed under the attempt
        error = outcome.error or {}  # kind store, or storage: a full disk (DESIGN §20, §28)
        kind, reason = error.get("kind", "store"), error.get("message", "the store failed")
        return _retry(task, store, settings, claimed, kind=kind, reason=reason)
    settle(store, _results(), job_id, outcome.status, report=outcome.report, error=outcome.error)
    return outcome.status.value


def _retry(
    task: Any, store: RedisJobStore, settings: Settings, claimed: JobRow, *, kind: str, reason: str
) -> str:
    """An attempt that did not finish: sent again while attempts remain, else failed."""
    if retry_or_fail(
        store, claimed.id, claimed.attempts, settings.max_attempts, kind=kind, reason=reason
    ):
        return "failed"
    send(task.app, store, claimed.id)
    return "requeued"


def send(app: Celery, store: RedisJobStore, job_id: str) -> None:
    """Send (again) a job's task; each send has its own task id."""
    n = store.mark_sent(job_id)
    app.send_task("texgen.render", args=[job_id], task_id=f"{job_id}.{n}", queue=QUEUE)


def send_ticket(app: Celery) -> None:
    """A ticket of no job of its own: it runs whatever fair share picks (or nothing)."""
    app.send_task("texgen.render", args=["*"], task_id=f"ticket.{uuid.uuid4().hex}", queue=QUEUE)


def wait_for_stores(settings: Settings, store: RedisJobStore, name: str) -> None:
    """Take no job before the result and asset stores answer: until then, say why in Redis
    (``/readyz`` lists it for every API process), and check again every 5 s."""
    stores = Stores.of(settings)
    while (wrong := stores.check()) is not None:
        logs.log(log, logging.ERROR, "worker not ready", error=wrong)
        store.set_unready(name, os.getpid(), wrong, 15)
        time.sleep(5.0)
    store.clear_unready(name)  # each prefork child makes stores of its own (s3fs is not fork-safe)


_asked_to_stop = threading.Event()


@signals.worker_shutting_down.connect  # type: ignore[untyped-decorator]
def _shutting_down(**_: Any) -> None:
    """A shutdown signal (SIGTERM, SIGINT, SIGQUIT) reached the worker: it is meant to end."""
    _asked_to_stop.set()


def run_worker(
    settings: Settings, concurrency: int, device_index: int | None, loglevel: str
) -> int:
    """``texgen worker``: a prefork Celery worker; each child makes its GL context. It is its
    own supervisor: a Celery worker that stops without being asked to — Celery ends on an
    "Unrecoverable error" when the broker goes away at the wrong moment (kombu's Redis
    channel, closed after the connection was collected: ``'NoneType' object has no attribute
    'hostname'``, cf. kombu #970), and a worker that exits and stays gone leaves its jobs
    queued for good — is started again, after a pause that grows to 5 s."""
    if device_index is not None:
        os.environ["TEXGEN_DEVICE_INDEX"] = str(device_index)
    os.environ["TEXGEN_WORKER_CONCURRENCY"] = str(concurrency)
    _state["settings"] = settings
    # unique even where every container has the host's name and pid 1 (host networking)
    name = f"texgen-{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:6]}@%h"
    os.environ["TEXGEN_WORKER_NAME"] = name.replace("%h", socket.gethostname())
    wait_for_stores(settings, RedisJobStore(settings.broker or ""), name)
    argv = ["worker", "--pool=prefork", f"--concurrency={concurrency}", f"--loglevel={loglevel}"]
    argv += ["-Q", QUEUE, "-n", name, "--without-gossip", "--without-mingle", "-E"]
    restarts = 0
    while True:
        make_app(settings).worker_main(argv)
        if _asked_to_stop.is_set():
            return 0
        restarts += 1
        logs.log(
            log,
            logging.ERROR,
            "the Celery worker stopped without being asked to: starting it again",
            restarts=restarts,
        )
        time.sleep(min(5.0, float(restarts)))
