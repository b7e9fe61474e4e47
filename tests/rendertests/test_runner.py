"""``texgen test DIR`` (DESIGN §25), run in-process on tiny suites: references written by
``--update``, per-renderer folders, JUnit read back with junitparser, the HTML report in
headless Chromium, bad input, and the ``--service`` mode against a real service whose
figures match the local run's (one comparison code)."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pytest
from junitparser import Failure, JUnitXml

from service.cli import main
from tests.queue.deploy import Deployment
from tests.rendertests.suites import CASES, copy_suite, nudge, paint, write_suite

pytestmark = pytest.mark.gl
FRAMES = [("cube", 0), ("cube", 1), ("sphere", 0), ("tetra", 0)]


def ref(suite: Path, case: str, k: int = 0) -> Path:
    return suite / case / f"frame_{k:04d}.png"


def run(suite: Path, *extra: str) -> int:
    return main(["test", str(suite), *extra])


@pytest.fixture(scope="module")
def approved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A suite whose references ``--update missing`` wrote from nothing (exit 0: written
    references pass)."""
    suite = write_suite(tmp_path_factory.mktemp("approved") / "suite")
    assert run(suite, "--update", "missing") == 0
    assert sorted(p.relative_to(suite).as_posix() for p in suite.glob("*/frame_*.png")) == [
        f"{c}/frame_{k:04d}.png" for c, k in FRAMES
    ]
    assert run(suite) == 0
    return suite


def test_update_missing_writes_only_what_is_missing(approved: Path, tmp_path: Path) -> None:
    suite = copy_suite(approved, tmp_path / "s")
    ref(suite, "cube", 1).unlink()
    paint(ref(suite, "sphere"))
    before = {p: p.read_bytes() for p in suite.glob("*/frame_*.png")}
    assert run(suite) == 1  # a missing reference fails, as a wrong one does
    assert not ref(suite, "cube", 1).exists()
    assert run(suite, "--update", "missing") == 1  # the painted sphere still fails
    assert ref(suite, "cube", 1).read_bytes() == ref(approved, "cube", 1).read_bytes()
    assert {p: p.read_bytes() for p in before} == before  # nothing else was touched
    assert run(suite, "--update", "failed") == 0
    assert ref(suite, "sphere").read_bytes() == ref(approved, "sphere").read_bytes()
    assert run(suite) == 0


def test_a_per_renderer_folder_replaces_the_case_folder(approved: Path, tmp_path: Path) -> None:
    suite = copy_suite(approved, tmp_path / "s")
    good = ref(suite, "sphere").read_bytes()
    paint(ref(suite, "sphere"))  # the generic reference no longer matches
    special = suite / "sphere@llvmpipe"
    special.mkdir()
    (special / "frame_0000.png").write_bytes(good)
    assert run(suite) == 0  # this renderer's folder is the one in use
    special.rename(suite / "sphere@nvidia")
    assert run(suite) == 1  # another renderer's folder is not
    (suite / "sphere@nvidia").rename(special)
    paint(special / "frame_0000.png")
    generic = ref(suite, "sphere").read_bytes()
    assert run(suite, "--update", "failed") == 0
    assert (special / "frame_0000.png").read_bytes() == good  # written where it is in use
    assert ref(suite, "sphere").read_bytes() == generic


def test_junit_names_the_failing_case_and_notes_a_warn(approved: Path, tmp_path: Path) -> None:
    suite = copy_suite(approved, tmp_path / "mysuite")
    paint(ref(suite, "cube", 1))
    nudge(ref(suite, "tetra"))  # tetra.json warns over 0.001: one step is a warn, a pass
    junit = tmp_path / "out" / "junit.xml"
    assert run(suite, "--junit", str(junit)) == 1
    xml = JUnitXml.fromfile(str(junit))
    (ts,) = list(xml)
    assert ts.name == "mysuite" and ts.tests == 4 and ts.failures == 1
    cases = {(tc.classname, tc.name): tc for tc in ts}
    assert sorted(cases) == [(c, f"frame_{k:04d}") for c, k in FRAMES]
    (failure,) = cases[("cube", "frame_0001")].result
    assert isinstance(failure, Failure)
    assert "over fail" in (failure.message or "") and "36 of" in (failure.message or "")
    warned = cases[("tetra", "frame_0000")]
    assert warned.is_passed and (warned.system_out or "").startswith("warn: ")
    assert all(cases[k].is_passed for k in (("cube", "frame_0000"), ("sphere", "frame_0000")))


BAD_CASES: list[tuple[str, Any]] = [
    ("metric", {**CASES["sphere"], "expect": {"metric": "mse"}}),
    ("threshold", {**CASES["sphere"], "expect": {"fail": 3}}),
    ("scene", {**CASES["sphere"], "layers": [{"effect": "nope"}]}),
    ("file", {**CASES["sphere"], "mesh": {"file": "meshes/none.obj"}}),
    ("json", "[1, 2"),
]


@pytest.mark.parametrize(("what", "doc"), BAD_CASES, ids=[b[0] for b in BAD_CASES])
def test_bad_input_exits_2(
    what: str, doc: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suite = write_suite(tmp_path / "s", {"sphere": CASES["sphere"]})
    if isinstance(doc, str):
        (suite / "sphere.json").write_text(doc)
    else:
        write_suite(suite, {"sphere": doc})
    assert run(suite) == 2
    assert "sphere.json" in capsys.readouterr().err
    assert run(tmp_path / "nowhere") == 2
    shutil.rmtree(suite)
    suite.mkdir()
    assert run(suite) == 2  # no case at all


def test_the_html_report_in_a_browser(approved: Path, tmp_path: Path, chrome: Any) -> None:
    """Every case with its reference, new frame and diff, loaded from the report's own
    files only; the filter shows only the failures."""
    suite = copy_suite(approved, tmp_path / "s")
    paint(ref(suite, "sphere"))
    report = tmp_path / "report"
    assert run(suite, "--html", str(report)) == 1
    chrome.get((report / "index.html").as_uri())
    sections = chrome.execute_script(
        "return [...document.querySelectorAll('section.case')].map(s => [s.id,"
        " [...s.querySelectorAll('.frame')].map(f => [...f.querySelectorAll('img')]"
        ".map(i => [i.alt.split(' ')[0], i.complete && i.naturalWidth]))])"
    )
    assert [s[0] for s in sections] == ["cube", "sphere", "tetra"]
    for _, frames in sections:
        for images in frames:  # reference, new, the reference again (hover), diff
            assert [a for a, _ in images] == ["reference", "new", "reference", "diff"], images
            assert all(w == 32 for _, w in images), images
    urls = chrome.execute_script(  # every URL the page names: its own files only
        "return [location.href, ...[...document.querySelectorAll('[src], [href]')]"
        ".map(e => e.src || e.href)]"
    )
    assert len(urls) == 1 + 4 * 4 and all(u.startswith(report.as_uri() + "/") for u in urls)
    page = (report / "index.html").read_text()
    assert "http" not in page and "url(" not in page and "@import" not in page  # no CDN
    assert "36 of" in chrome.page_source  # the figures
    chrome.find_element("id", "only-failures").click()
    shown = chrome.execute_script(
        "return [...document.querySelectorAll('.frame')].filter(f => f.offsetParent)"
        ".map(f => f.dataset.case)"
    )
    assert shown == ["sphere"]


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Any:
    d = Deployment(tmp_path_factory.mktemp("svc"), auth="keys", result_cache=1).start()
    yield d, d.key("ci", "jobs:read", "jobs:write", "assets:write")
    d.stop()


def test_the_service_mode_compares_as_the_local_run(
    service: Any, approved: Path, tmp_path: Path
) -> None:
    d, key = service
    suite = copy_suite(approved, tmp_path / "s")
    paint(ref(suite, "cube", 1))
    nudge(ref(suite, "tetra"))
    remote, local = tmp_path / "remote.xml", tmp_path / "local.xml"
    args = ("--service", d.api.url, "--key", key)
    assert run(suite, *args, "--junit", str(remote)) == 1
    assert run(suite, "--junit", str(local)) == 1

    def results(path: Path) -> dict[tuple[str, str], tuple[str, str]]:
        (ts,) = list(JUnitXml.fromfile(str(path)))
        return {
            (tc.classname, tc.name): (
                "".join(r.message or "" for r in tc.result),
                (tc.system_out or "").split(": ", 1)[-1],
            )
            for tc in ts
        }

    assert results(remote) == results(local)  # the same figures, to the digit
    assert run(suite, *args[:2], "--key", "tg_wrong_key") == 2  # refused (401): bad input
    (suite / "new.json").write_text('{"mesh": {"builtin": "cube"}, "frames": {"count": 0}}')
    assert run(suite) == 2
