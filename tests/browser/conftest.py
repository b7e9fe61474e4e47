"""The playground in a real browser: Debian's chromium driven by selenium (chromedriver),
against a real ``texgen serve``. Skipped without chromium and chromedriver, except in CI
(``.ci/run`` sets TEXGEN_REQUIRE_BROWSER; ``make test`` installs them). A failing test leaves
a screenshot in tests/browser/failures/."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.api.server import Server
from tests.browser.driver import start_chrome

FAILURES = Path(__file__).parent / "failures"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[Any]) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()  # type: ignore[attr-defined]
    if report.when == "call":
        item.stash[FAILED] = report.failed


FAILED = pytest.StashKey[bool]()


@pytest.fixture(scope="session")
def playground_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = Server(tmp_path_factory.mktemp("playground"), workers=2, render_wait_s=30).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="session")
def chrome(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    driver = start_chrome(tmp_path_factory.mktemp("chrome"))
    yield driver
    driver.quit()


@pytest.fixture
def page(chrome: Any, playground_server: Server, request: pytest.FixtureRequest) -> Iterator[Any]:
    """The playground, freshly loaded; a screenshot on failure."""
    chrome.get_log("browser")  # each test sees only its own console messages
    chrome.get(playground_server.url + "/")
    yield chrome
    if request.node.stash.get(FAILED, False):
        FAILURES.mkdir(exist_ok=True)
        chrome.save_screenshot(str(FAILURES / f"{request.node.name}.png"))
