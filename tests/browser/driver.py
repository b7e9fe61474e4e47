"""Headless Debian chromium driven by selenium (chromedriver): found, or the test skipped
(failed in CI, where ``.ci/run`` sets TEXGEN_REQUIRE_BROWSER; ``make test`` installs them)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import pytest

HEADLESS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
)
WEBGL = ("--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist")
"""WebGL2 on SwiftShader (the CPU), for pages that draw."""


def require(message: str) -> None:
    """Skip, or fail where CI requires the browser tools."""
    if os.environ.get("TEXGEN_REQUIRE_BROWSER"):
        pytest.fail(message)
    pytest.skip(message)


def need_browser() -> tuple[str, str]:
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium and driver:
        return chromium, driver
    require("chromium and chromedriver are not installed (scripts/system-deps.sh)")
    raise AssertionError  # unreachable


def start_chrome(user_data: Path, *, webgl: bool = False, size: str = "1400,1000") -> Any:
    chromium, chromedriver = need_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in (*HEADLESS, *(WEBGL if webgl else ("--disable-gpu",))):
        opts.add_argument(arg)
    opts.add_argument(f"--window-size={size}")
    opts.add_argument(f"--user-data-dir={user_data}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=opts, service=Service(executable_path=chromedriver))
    driver.set_script_timeout(60)
    return driver
