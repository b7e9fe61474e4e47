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
import shutil
import signal
import threading
import time
from multiprocessing.connection import Connection
from multiprocessing.synchronize import Event as MPEvent
from pathlib import Path
from typing import Any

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
    from renderer.render import RenderCancelledError, render_scene
    from schemas import Limits, SceneError, parse_scene_json
    from service.assets import AssetStore
    from service.results import ResultStore

    job_id: str = job["id"]
    results = ResultStore(cfg["results"])
    tmp = Path(cfg["data_dir"]) / "tmp" / f"{job_id}-{job['attempt']}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    fault = job.get("fault")
    try:
        limits = Limits.model_validate(cfg["limits"])
        scene = parse_scene_json(job["scene"], limits)

        def progress(done: int, total: int) -> None:
            conn.send(("progress", job_id, done, total))
            inject(fault, done)

        report = render_scene(
            scene,
            tmp,
            limits=limits,
            progress=progress,
            cancelled=cancel.is_set,
            png_compression=cfg["png_compression"],
            encode_threads=cfg["encode_threads"],
            assets=AssetStore(Path(cfg["assets"])).lookup,
        )
        results.publish(tmp, job_id)
        conn.send(("done", job_id, report))
    except RenderCancelledError:
        shutil.rmtree(tmp, ignore_errors=True)
        conn.send(("cancelled", job_id))
    except SceneError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        errors = [e.as_dict() for e in exc.errors]
        conn.send(("failed", job_id, {"kind": "invalid", "message": str(exc), "errors": errors}))
    except Exception as exc:  # an error while rendering: reported, the worker lives on
        shutil.rmtree(tmp, ignore_errors=True)
        log.exception("render failed", extra={"job_id": job_id})
        conn.send(("failed", job_id, {"kind": "render", "message": f"{type(exc).__name__}: {exc}"}))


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
