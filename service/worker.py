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
from pathlib import Path
from typing import Any

from schemas.jobs import JobStatus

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


def inject(fault: str | None, frame: int) -> None:
    """Test-only faults (``TEXGEN_FAULT_INJECTION``), triggered after the first frame."""
    if fault is None:
        return
    if fault == "slow":
        time.sleep(0.25)
    elif frame >= 1 and fault == "crash":
        os.kill(os.getpid(), signal.SIGKILL)
    elif frame >= 1 and fault == "segfault":
        ctypes.string_at(0)
    elif frame >= 1 and fault == "hang":
        while True:
            time.sleep(3600)


def run_job(conn: Connection, cancel: MPEvent, job: dict[str, Any], cfg: dict[str, Any]) -> None:
    from schemas import Limits
    from service.assets import AssetStore
    from service.attempt import run_attempt
    from service.results import ResultStore

    job_id: str = job["id"]
    fault = job.get("fault")

    def progress(done: int, total: int) -> None:
        conn.send(("progress", job_id, done, total))
        inject(fault, done)

    outcome = run_attempt(
        job_id,
        job["scene"],
        Path(cfg["data_dir"]) / "tmp" / f"{job_id}-{job['attempt']}-{os.getpid()}",
        limits=Limits.model_validate(cfg["limits"]),
        png_compression=cfg["png_compression"],
        results=ResultStore(cfg["results"]),
        assets=AssetStore(Path(cfg["assets"])),
        progress=progress,
        cancelled=cancel.is_set,
        encode_threads=cfg["encode_threads"],
    )
    if outcome.status == JobStatus.succeeded:
        conn.send(("done", job_id, outcome.report))
    elif outcome.status == JobStatus.cancelled:
        conn.send(("cancelled", job_id))
    else:
        conn.send(("failed", job_id, outcome.error))


def main(index: int, conn: Connection, cancel: MPEvent, cfg: dict[str, Any]) -> None:
    """The worker process: context once, then jobs until told to stop or the pipe closes."""
    die_with_parent(cfg["parent_pid"])
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the API, which drains us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.environ["LP_NUM_THREADS"] = str(cfg["gl_threads"])
    from service import logs

    logs.setup(cfg.get("log_level", "INFO"))
    from renderer.gl.context import get_context, renderer_string

    try:
        ctx = get_context()
    except Exception as exc:
        conn.send(("broken", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", os.getpid(), renderer_string(ctx)))
    logs.log(log, logging.INFO, "worker ready", worker=index, pid=os.getpid())
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg[0] == "stop":
            return
        job = msg[1]
        token = logs.job_id.set(job["id"])
        try:
            run_job(conn, cancel, job, cfg)
        finally:
            logs.job_id.reset(token)
