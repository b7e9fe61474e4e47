"""A GL worker process of the embedded pool.

Started with the ``spawn`` method (a fresh interpreter: no GL state is inherited). It creates
its GL context once, keeps its program, mesh and texture caches across jobs, and talks to the
supervisor over one pipe. It never outlives the API process: the kernel kills it when its parent
dies (``PR_SET_PDEATHSIG``), and a watchdog thread exits if it is re-parented.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import threading
import time
from multiprocessing.connection import Connection
from multiprocessing.synchronize import Event as MPEvent
from typing import Any

from service.backend.embedded.messages import Broken, Finished, Progress, Ready, RunJob, WorkerStart
from service.core.settings import Settings
from service.files.stores import Stores

log = logging.getLogger("texgen.worker")

PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def gl_limits(info: dict[str, Any]) -> dict[str, int]:
    """What this GL can make (DESIGN §28): the API checks submitted scenes against it."""
    return {
        "max_texture_size": int(info["GL_MAX_TEXTURE_SIZE"]),
        "max_renderbuffer_size": int(info["GL_MAX_RENDERBUFFER_SIZE"]),
        "max_samples": int(info["GL_MAX_SAMPLES"]),
    }


def run_job(
    conn: Connection, cancel: MPEvent, job: RunJob, settings: Settings, stores: Stores
) -> None:
    from service.jobs.attempt import run_attempt

    def progress(done: int, total: int) -> None:
        conn.send(Progress(job.id, done, total))
        if job.fault is not None:
            from testing.faults import inject

            inject(job.fault, done)

    outcome = run_attempt(
        job.id,
        job.scene,
        settings.scratch_dir / f"{job.id}-{job.attempt}-{os.getpid()}",
        limits=settings.limits,
        png_compression=settings.png_compression,
        results=stores.results,
        assets=stores.assets,
        progress=progress,
        cancelled=cancel.is_set,
        encode_threads=settings.encoders_per_worker(),
        cached=job.cached,
        disk_slack=settings.disk_reserve_mb << 20,
    )
    conn.send(Finished(job.id, outcome.status.value, outcome.report, outcome.error))


def main(
    index: int, conn: Connection, cancel: MPEvent, settings: Settings, start: WorkerStart
) -> None:
    """The worker process: context once, then jobs until told to stop or the pipe closes."""
    die_with_parent(start.parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the API, which drains us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.environ["LP_NUM_THREADS"] = str(settings.threads_per_worker())
    from service.core import logs

    logs.setup(start.log_level)
    from renderer.gl.context import close_context, get_context, renderer_string

    try:
        ctx = get_context()
    except Exception as exc:
        conn.send(Broken(f"{type(exc).__name__}: {exc}"))
        return
    # ready means able to run a job: the renderer's modules are imported now (a second on a
    # small machine), not inside the first job's time limit, and the stores answer (DESIGN
    # §20: a wrong secret or a missing bucket shows in /readyz instead of failing jobs)
    import renderer.render  # noqa: F401

    stores = Stores.of(settings)
    wrong = stores.check()
    if wrong is not None:
        conn.send(Broken(wrong))
        return

    conn.send(Ready(os.getpid(), renderer_string(ctx), gl_limits(ctx.info)))
    logs.log(log, logging.INFO, "worker ready", worker=index, pid=os.getpid())
    try:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                return
            if not isinstance(msg, RunJob):
                return
            token = logs.job_id.set(msg.id)
            try:
                run_job(conn, cancel, msg, settings, stores)
            finally:
                logs.job_id.reset(token)
    finally:
        close_context()  # the kept depth maps and the context, released before the exit
