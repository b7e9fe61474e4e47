"""The distributed back-end's ``JobQueue``, on the API side: ``texgen serve --broker redis://…``
enqueues (one Celery task per job: a ticket, ``tasks``), cancels, reaps jobs whose worker went
silent and inspects the workers."""

from __future__ import annotations

import logging
import threading
import time

from kombu.exceptions import OperationalError

from schemas.expect import renderer_key
from schemas.jobs import JobStatus, Worker
from service.backend.distributed.store import RedisJobStore
from service.backend.distributed.tasks import QUEUE, make_app, send, send_ticket
from service.core import logs
from service.core.metrics import Metrics
from service.core.settings import Settings
from service.files.results import ResultStore
from service.jobs.retention import expire

log = logging.getLogger("texgen.celery")


class CeleryQueue:
    """The ``JobQueue`` of ``texgen serve --broker``: enqueue, cancel, reap, inspect."""

    def __init__(
        self, settings: Settings, store: RedisJobStore, metrics: Metrics, results: ResultStore
    ) -> None:
        self.settings = settings
        self.store = store
        self.metrics = metrics
        self.results = results
        self.app = make_app(settings)
        self.draining = False
        self.stopping = threading.Event()
        self.threads: list[threading.Thread] = []
        self.seen: list[Worker] = []
        self.seen_at = 0.0
        self.cleaned = 0.0

    def start(self) -> None:
        self.store.publish_defaults(self.settings.quota_running_jobs)
        if n := self.store.backfill_tenants():
            logs.log(log, logging.INFO, "jobs from before tenants made local's", jobs=n)
        if n := self.store.backfill_indexes():
            logs.log(log, logging.INFO, "jobs from before the list's indexes indexed", jobs=n)
        for target in (self._reap_loop, self._inspect_loop):
            t = threading.Thread(target=target, daemon=True, name=target.__name__)
            t.start()
            self.threads.append(t)

    def drain(self) -> None:
        self.draining = True
        self.stopping.set()
        for t in self.threads:
            t.join(timeout=5)
        self.store.close()

    def enqueue(self, job_id: str) -> None:
        """Send the job's ticket. The job is stored already: when the broker is away the
        reaper's spare ticket runs it once the broker is back (a 202 is kept, not a 500)."""
        try:
            send(self.app, self.store, job_id)
        except OperationalError as exc:  # kombu's: the broker connection failed
            logs.log(log, logging.WARNING, "ticket not sent; the reaper sends one", error=str(exc))

    def cancel(self, job_id: str) -> None:
        """The flag is set (the task stops before its next frame); if it has not stopped
        after the grace period, its child is killed by revoke(terminate=True)."""

        def later() -> None:
            if self.stopping.wait(self.settings.cancel_grace_s):
                return
            row = self.store.get(job_id)
            if row is not None and row.status == JobStatus.running:
                task = self.store.field(job_id, "task")  # the ticket that runs it
                if task:
                    self.app.control.revoke(task, terminate=True, signal="SIGKILL")
                logs.log(
                    log, logging.WARNING, "revoked a job that ignored its cancel", job_id=job_id
                )

        threading.Thread(target=later, daemon=True).start()

    def ready(self) -> bool:
        return any(w.state in ("idle", "busy") for w in self.seen)

    def workers(self) -> list[Worker]:
        """The workers Celery sees, and those that take no job yet, with the reason."""
        unready: list[Worker] = []
        for name, info in self.store.unready():
            unready.append(
                Worker(
                    index=len(self.seen) + len(unready),
                    pid=info.get("pid"),
                    state="starting",
                    gl_renderer=name,
                    job=None,
                    restarts=0,
                    error=info.get("error"),
                )
            )
        return [*self.seen, *unready]

    def depth(self) -> int:
        return self.store.queued()

    def _inspect_loop(self) -> None:
        while not self.stopping.is_set():
            try:
                insp = self.app.control.inspect(timeout=1.0)
                stats = insp.stats() or {}
                active = insp.active() or {}
                seen = []
                for i, (name, st) in enumerate(sorted(stats.items())):
                    jobs = [t["args"][0] for t in active.get(name, []) if t.get("args")]
                    pool = st.get("pool", {})
                    seen.append(
                        Worker(
                            index=i,
                            pid=int(st.get("pid", 0)) or None,
                            state="busy" if jobs else "idle",
                            gl_renderer=f"{name} (prefork × {pool.get('max-concurrency', '?')})",
                            renderer_key=renderer_key(self.store.renderer_of(name)),
                            job=jobs[0] if jobs else None,
                            restarts=0,
                        )
                    )
                self.seen, self.seen_at = seen, time.monotonic()
            except Exception as exc:  # the broker is away: no worker is known to be ready
                self.seen = []
                logs.log(log, logging.WARNING, "inspect failed", error=str(exc))
            self.stopping.wait(2.0)

    def _reap_loop(self) -> None:
        while not self.stopping.wait(1.0):
            try:
                self.reap()
            except Exception as exc:  # Redis restarting: try again next second
                logs.log(log, logging.WARNING, "reaper skipped", error=str(exc))

    def reap(self) -> None:
        now = self.store.now()  # the heartbeats' clock, not this host's
        for job_id in self.store.ids("running"):
            beat = self.store.field(job_id, "heartbeat")
            if beat and now - float(beat) > self.settings.lease_s:
                row = self.store.get(job_id)
                if row is None:
                    continue
                if row.cancel_requested:
                    self.store.finish(job_id, JobStatus.cancelled)
                elif self.store.requeue(job_id, "its worker stopped sending heartbeats"):
                    send(self.app, self.store, job_id)
        queued = self.store.ids("queued")
        for job_id in queued:
            sends = int(self.store.field(job_id, "sends") or 0)
            created = float(self.store.field(job_id, "created_at") or now)
            if sends == 0 and now - created > 5.0:
                send(self.app, self.store, job_id)
        # jobs wait but no ticket does (each was spent on a tenant then at its running quota,
        # or a job ended where no ticket follows — cancelled, revoked, a quota raised): one
        # spare ticket, so a free worker picks again; more are sent as jobs finish
        if queued and not self.store.backlog(QUEUE):
            send_ticket(self.app)
        if now - self.cleaned > self.settings.cleanup_interval_s:
            self.cleaned = now
            expire(self.store, self.results, self.settings.retention_s, self.settings.stale_s())
