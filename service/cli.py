"""``texgen``: the renderer's commands plus ``serve`` and ``submit``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from renderer import cli as renderer_cli
from renderer.pipeline import frame_name


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from service import logs
    from service.app import create_app
    from service.settings import Settings

    overrides: dict[str, Any] = {}
    if args.workers is not None:
        overrides["workers"] = args.workers
    if args.data_dir is not None:
        overrides["data_dir"] = Path(args.data_dir)
    if args.broker is not None:
        overrides["broker"] = args.broker
    settings = Settings(**overrides)
    logs.setup(args.log_level.upper())
    uvicorn.run(
        create_app(settings),
        host=args.host,
        port=args.port,
        log_config=None,
        access_log=False,
        timeout_graceful_shutdown=int(settings.drain_grace_s) + 5,
    )
    return 0


def cmd_worker(args: argparse.Namespace) -> int:
    from service import logs
    from service.celery_backend import run_worker
    from service.settings import Settings

    overrides: dict[str, Any] = {}
    if args.broker is not None:
        overrides["broker"] = args.broker
    if args.data_dir is not None:
        overrides["data_dir"] = Path(args.data_dir)
    settings = Settings(**overrides)
    if not settings.broker:
        print("error: texgen worker needs --broker redis://… (or TEXGEN_BROKER)", file=sys.stderr)
        return 2
    logs.setup(args.log_level.upper())
    return run_worker(settings, args.concurrency, args.device_index, args.log_level)


def cmd_submit(args: argparse.Namespace) -> int:
    import httpx
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    console = Console(stderr=True)
    text = sys.stdin.read() if args.scene == "-" else Path(args.scene).read_text()
    out = Path(args.out)
    with httpx.Client(base_url=args.server, timeout=httpx.Timeout(30.0, read=None)) as client:
        r = client.post("/v1/jobs", content=text, headers={"content-type": "application/json"})
        if r.status_code >= 400:
            _print_problem(r)
            return 2 if r.status_code in (413, 415, 422) else 1
        job = r.json()
        total = job["progress"]["frames_total"]
        final: dict[str, Any] = {}
        with Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=console,
            disable=args.quiet,
        ) as bar:
            task = bar.add_task(f"job {job['id']}", total=total)
            with client.stream("GET", f"/v1/jobs/{job['id']}/events") as events:
                name = ""
                for line in events.iter_lines():
                    if line.startswith("event:"):
                        name = line[6:].strip()
                    elif line.startswith("data:"):
                        data = json.loads(line[5:])
                        if name == "progress":
                            bar.update(task, completed=data["frames_done"])
                        elif name == "queued" and data.get("reason"):
                            bar.update(task, completed=0, description=f"retry: {data['reason']}")
                        elif name in ("succeeded", "failed", "cancelled"):
                            final = data
                            bar.update(task, completed=total if name == "succeeded" else None)
                            break
        job = client.get(f"/v1/jobs/{job['id']}").json()
        if job["status"] != "succeeded":
            err = job.get("error") or final.get("error") or {}
            print(
                f"error: job {job['id']} {job['status']}: {err.get('message', '')}", file=sys.stderr
            )
            for e in err.get("errors") or []:
                print(f"error: {e['pointer'] or '/'}: {e['message']}", file=sys.stderr)
            return 2 if err.get("kind") == "invalid" else 1
        _download(client, job["links"], out)
        if not args.quiet:
            console.print(
                f"job {job['id']} succeeded in {job['attempts']} attempt(s):"
                f" {len(job['links']['frames'])} frame files → {out}"
            )
    return 0


def _download(client: Any, links: dict[str, Any], out: Path) -> None:
    """Every result of a job into ``out``, frames named as ``texgen render`` names them."""
    out.mkdir(parents=True, exist_ok=True)
    for url in [
        *links["frames"],
        *links.get("animations", []),
        *links.get("bakes", []),
        links.get("scene"),
        links.get("mask"),
        links["texcoords"],
        links["report"],
    ]:
        if not url:
            continue
        name = url.rsplit("/", 1)[-1]
        if "/frames/" in url:
            n, fmt = name.split(".")
            name = frame_name(int(n), fmt)
        with client.stream("GET", url) as resp, (out / name).open("wb") as f:
            resp.raise_for_status()
            for chunk in resp.iter_bytes():
                f.write(chunk)


def _print_problem(r: Any) -> None:
    try:
        p = r.json()
    except ValueError:
        print(f"error: HTTP {r.status_code}: {r.text[:200]}", file=sys.stderr)
        return
    print(f"error: HTTP {r.status_code}: {p.get('detail') or p.get('title')}", file=sys.stderr)
    for e in p.get("errors") or []:
        print(f"error: {e.get('pointer') or '/'}: {e.get('message')}", file=sys.stderr)


def parser() -> argparse.ArgumentParser:
    p = renderer_cli.parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    s = sub.add_parser("serve", help="run the HTTP service with an embedded worker pool")
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=int, default=8000)
    s.add_argument("--workers", type=int, default=None, help="GL worker processes")
    s.add_argument("--data-dir", default=None, help="job table, results and assets")
    s.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    s.add_argument("--broker", default=None, help="redis://…: enqueue to Celery workers instead")
    s.set_defaults(func=cmd_serve)
    w = sub.add_parser("worker", help="run a Celery GL worker for texgen serve --broker")
    w.add_argument("--broker", default=None, help="redis://… (or TEXGEN_BROKER)")
    w.add_argument("--concurrency", type=int, default=1, help="prefork children (GL contexts)")
    w.add_argument("--device-index", type=int, default=None, help="EGL device (GPU) index")
    w.add_argument("--data-dir", default=None, help="shared results and assets directory")
    w.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    w.set_defaults(func=cmd_worker)
    m = sub.add_parser("submit", help="submit a scene to a server, follow it, download results")
    m.add_argument("scene", help="scene JSON file, or - for standard input")
    m.add_argument("--server", default="http://127.0.0.1:8000")
    m.add_argument("-o", "--out", default="out", help="output directory")
    m.add_argument("-q", "--quiet", action="store_true")
    m.set_defaults(func=cmd_submit)
    return p


def main(argv: list[str] | None = None) -> int:
    return renderer_cli.main(argv, parser)


if __name__ == "__main__":
    sys.exit(main())
