"""The playground in a real browser: Debian's chromium driven by selenium (chromedriver),
against a real ``texgen serve`` (auth off, and one with API keys). Skipped without chromium
and chromedriver, except in CI (``.ci/run`` sets TEXGEN_REQUIRE_BROWSER; ``make test``
installs them). A failing test leaves a screenshot in tests/browser/failures/."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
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


def create_key(data_dir: Path, tenant: str, *scopes: str) -> str:
    """``texgen keys create``, as an operator runs it; the key's secret form."""
    cmd = [sys.executable, "-m", "service.cli", "keys", "create", "--data-dir", str(data_dir)]
    cmd += ["--tenant", tenant, *(arg for s in scopes for arg in ("--scope", s))]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    created: dict[str, Any] = json.loads(done.stdout)
    assert created["tenant"] == tenant and sorted(created["scopes"]) == sorted(scopes)
    key: str = created["key"]
    return key


@dataclass
class KeysService:
    server: Server
    key: str  # jobs:read, jobs:write, assets:write: all the playground does
    read_only: str  # jobs:read alone: a render is refused with 403


@pytest.fixture(scope="module")
def keys_service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[KeysService]:
    """A ``texgen serve`` with API keys (DESIGN §18), and two keys made with the CLI."""
    data = tmp_path_factory.mktemp("keys")
    key = create_key(data, "studio", "jobs:read", "jobs:write", "assets:write")
    read_only = create_key(data, "studio", "jobs:read")
    srv = Server(data, workers=1, render_wait_s=30, auth="keys").start()
    yield KeysService(srv, key, read_only)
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
