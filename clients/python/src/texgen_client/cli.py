"""``texgen-client submit | wait | download`` — and ``texgen submit`` / ``texgen wait``,
which register the same commands (``add_commands``).

Exit codes (as Deadline's ``job wait``): 0 succeeded, 1 failed or cancelled (or the service
could not be reached), 2 bad input or an unknown job, 3 timed out."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

import httpx

from texgen_client._base import DEFAULT_URL
from texgen_client.client import Client
from texgen_client.errors import JobFailedError, NotFoundError, ProblemError, WaitTimeoutError
from texgen_client.models import Event, Job

OK, FAILED, BAD_INPUT, TIMED_OUT = 0, 1, 2, 3
BAD_INPUT_STATUSES = (400, 404, 405, 413, 415, 422)


def _say(*parts: object) -> None:
    print(*parts, file=sys.stderr)


def _client(args: argparse.Namespace) -> Client:
    return Client(args.server, args.key)


def _progress(quiet: bool) -> Callable[[Job, Event], None] | None:
    """A one-line progress report on stderr (rewritten in place on a terminal)."""
    if quiet:
        return None
    tty = sys.stderr.isatty()

    def show(job: Job, event: Event) -> None:
        line = f"job {job.id}: {job.status} {job.progress.frames_done}/{job.progress.frames_total}"
        if event.event == "queued" and event.data.get("reason"):
            line += f" (retry: {event.data['reason']})"
        if tty:
            sys.stderr.write("\r" + line.ljust(60) + ("\n" if job.done else ""))
            sys.stderr.flush()
        elif event.event != "progress" or job.done:
            _say(line)

    return show


def _ended(job: Job) -> int:
    """Report a final job; its exit code."""
    if job.status == "succeeded":
        return OK
    _say(f"error: {job.describe()}")
    for e in job.error.errors if job.error else []:
        _say(f"error: {e.pointer or '/'}: {e.message}")
    return BAD_INPUT if job.error is not None and job.error.kind == "invalid" else FAILED


def _guarded(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """The command, its errors turned into messages and exit codes."""

    def command(args: argparse.Namespace) -> int:
        try:
            return run(args)
        except WaitTimeoutError as exc:
            _say(f"error: {exc} (the job goes on)")
            return TIMED_OUT
        except ProblemError as exc:
            for line in exc.describe().splitlines():
                _say(f"error: {line.strip()}")
            return BAD_INPUT if exc.status in BAD_INPUT_STATUSES else FAILED
        except JobFailedError as exc:
            return _ended(exc.job)
        except (OSError, ValueError) as exc:  # a scene file missing, not JSON, a bad id
            _say(f"error: {exc}")
            return BAD_INPUT
        except httpx.TransportError as exc:
            _say(f"error: {type(exc).__name__}: {exc}")
            return FAILED

    return command


def _read_scene(path: str) -> dict[str, Any]:
    text = sys.stdin.read() if path == "-" else Path(path).read_text()
    doc = json.loads(text)
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: a scene is a JSON object")
    return doc


def cmd_submit(args: argparse.Namespace) -> int:
    scene = _read_scene(args.scene)
    labels = dict(lab.split("=", 1) for lab in args.label or [])
    with _client(args) as client:
        job = client.submit(scene, labels=labels or None, cache=not args.no_cache)
        if not args.quiet:
            _say(f"job {job.id} {job.status}")
        job = client.wait(job, timeout=args.timeout, on_progress=_progress(args.quiet))
        if job.status != "succeeded":
            return _ended(job)
        done = client.download(job, args.out)
        if not args.quiet:
            _say(f"{job.describe()} → {args.out} ({_files(done.written, done.skipped)})")
    return OK


def _files(written: list[Path], skipped: list[Path]) -> str:
    out = f"{len(written)} file(s) written"
    return out + (f", {len(skipped)} already current" if skipped else "")


def cmd_wait(args: argparse.Namespace) -> int:
    with _client(args) as client:
        try:
            job = client.wait(args.job, timeout=args.timeout, on_progress=_progress(args.quiet))
        except NotFoundError:
            _say(f"error: no job {args.job}")
            return BAD_INPUT
        if not args.quiet and job.status == "succeeded":
            _say(job.describe())
        if args.json:
            print(json.dumps(job.raw))
    return _ended(job)


def cmd_download(args: argparse.Namespace) -> int:
    with _client(args) as client:
        try:
            done = client.download(args.job, args.out)
        except NotFoundError:
            _say(f"error: no job {args.job}")
            return BAD_INPUT
        if not args.quiet:
            _say(f"job {args.job} → {args.out} ({_files(done.written, done.skipped)})")
    return OK


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--server",
        default=os.environ.get("TEXGEN_URL") or DEFAULT_URL,
        help=f"the service (default: TEXGEN_URL, else {DEFAULT_URL})",
    )
    p.add_argument(
        "--key", default=os.environ.get("TEXGEN_KEY"), help="an API key (default: TEXGEN_KEY)"
    )
    p.add_argument(
        "--timeout", type=float, default=None, help="seconds to wait for the job (exit 3 after)"
    )
    p.add_argument("-q", "--quiet", action="store_true")


def add_commands(sub: Any, names: Sequence[str] = ("submit", "wait", "download")) -> None:
    """Register the commands ``names`` on an argparse ``add_subparsers()`` object."""
    if "submit" in names:
        s = sub.add_parser("submit", help="submit a scene, follow it, download its results")
        s.add_argument("scene", help="scene JSON file, or - for standard input")
        s.add_argument("-o", "--out", default="out", help="output directory")
        s.add_argument("--label", action="append", help="KEY=VALUE, repeat for several")
        s.add_argument("--no-cache", action="store_true", help="render even if one succeeded")
        _common(s)
        s.set_defaults(func=_guarded(cmd_submit))
    if "wait" in names:
        w = sub.add_parser("wait", help="wait for a job; exit 0 succeeded, 1 failed, 3 timeout")
        w.add_argument("job", help="the job's id")
        w.add_argument("--json", action="store_true", help="print the final job as JSON")
        _common(w)
        w.set_defaults(func=_guarded(cmd_wait))
    if "download" in names:
        d = sub.add_parser("download", help="download a succeeded job's results")
        d.add_argument("job", help="the job's id")
        d.add_argument("-o", "--out", default="out", help="output directory")
        _common(d)
        d.set_defaults(func=_guarded(cmd_download))


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="texgen-client", description=__doc__)
    add_commands(p.add_subparsers(dest="command", required=True))
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
