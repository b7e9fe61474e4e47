"""``texgen test DIR``: run every case of a suite, here or on a service, write or refresh
references (``--update``), report (console, ``--junit``, ``--html``). Exit 0 when every
frame passes (a warn passes), 1 on a fail, 2 on bad input (DESIGN §25)."""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from service.rendertests.suite import Case, Outcome, SuiteError, load

UPDATES = ("missing", "failed", "all")


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    t = sub.add_parser(
        "test",
        help="run a render-test suite: DIR/<case>.json scenes against DIR/<case>/frame_NNNN.png",
        description=__doc__,
    )
    t.add_argument("dir", help="the suite: <case>.json and <case>/ (or <case>@<renderer>/)")
    t.add_argument("--service", metavar="URL", help="render and compare on this service")
    t.add_argument("--key", help="its API key (jobs:read, jobs:write, assets:write)")
    t.add_argument("--update", choices=UPDATES, help="write references: missing, failed, all")
    t.add_argument("--junit", metavar="FILE", help="write JUnit XML here")
    t.add_argument("--html", metavar="DIR", help="write a static HTML report into DIR")
    t.set_defaults(func=main)


def _wants(update: str | None, o: Outcome) -> bool:
    if o.new is None or not o.new.is_file():
        return False  # nothing rendered to approve
    if update == "all":
        return True
    if update == "failed":
        return o.verdict == "fail"
    return update == "missing" and o.reference is None


def apply_update(update: str | None, cases: list[Case], outcomes: list[Outcome]) -> None:
    """Copy new frames over references into the folder in use for each case (its
    ``@<renderer>`` folder when it has one); those outcomes pass, marked written."""
    folders = {c.name: c.references for c in cases}
    for o in outcomes:
        if not _wants(update, o):
            continue
        assert o.new is not None
        target = o.reference or folders[o.case] / o.new.name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(o.new, target)
        o.reference, o.written, o.verdict = target, True, "pass"
        o.message = f"reference written: {target}"


Runner = Callable[[Case, Path], list[Outcome]]


def _runner(args: argparse.Namespace) -> tuple[Runner, str | None, Callable[[], None]]:
    """How a case runs (locally or on the service), the renderer key it runs on, and what
    closes the connection."""
    if args.service:
        from service.rendertests.remote import Service, run_case

        service = Service(args.service, args.key)
        try:
            key = service.renderer_key()
        except Exception:
            service.close()
            raise
        return (lambda case, work: run_case(case, service, work)), key, service.close
    from service.rendertests.local import renderer_key_here
    from service.rendertests.local import run_case as run_local

    return run_local, renderer_key_here(), lambda: None


def _frames_of(args: argparse.Namespace) -> Callable[[dict[str, object]], int]:
    from service.rendertests.local import frame_count

    return frame_count


def _run_all(
    cases: list[Case], run: Callable[[Case, Path], list[Outcome]], work: Path
) -> tuple[list[Outcome], bool]:
    from rich.console import Console
    from rich.progress import Progress
    from texgen_client import ProblemError

    outcomes: list[Outcome] = []
    bad = False
    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task("render tests", total=len(cases))
        for case in cases:
            bar.update(task, description=case.name)
            t0 = time.perf_counter()
            try:
                done = run(case, work)
            except ProblemError as exc:
                bad = bad or 400 <= exc.status < 500
                done = [Outcome(case.name, k, "fail", str(exc)) for k in range(case.frames)]
            for o in done:
                o.seconds = (time.perf_counter() - t0) / max(1, len(done))
            outcomes += done
            bar.advance(task)
    return outcomes, bad


def main(args: argparse.Namespace) -> int:
    suite = Path(args.dir)
    run, key, close = _runner(args)
    try:
        cases = load(suite, key, _frames_of(args))
    except SuiteError as exc:
        close()
        print(f"error: {exc}", file=sys.stderr)
        return 2
    work = Path(tempfile.mkdtemp(prefix="texgen-test-"))
    try:
        outcomes, bad = _run_all(cases, run, work)
        apply_update(args.update, cases, outcomes)
        for o in outcomes:
            print(f"{o.verdict.upper():4} {o.case}/{o.name}: {o.message}")
        name = suite.resolve().name
        if args.junit:
            from service.rendertests.reports import write_junit

            write_junit(Path(args.junit), name, outcomes)
        if args.html:
            from service.rendertests.reports import write_html

            print(f"report: {write_html(Path(args.html), name, outcomes)}")
    finally:
        close()
        shutil.rmtree(work, ignore_errors=True)
    failed = sum(o.verdict == "fail" for o in outcomes)
    print(f"{len(outcomes) - failed} passed, {failed} failed (renderer {key or 'unknown'})")
    return 2 if bad else 1 if failed else 0
