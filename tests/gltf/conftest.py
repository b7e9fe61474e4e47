"""glb checks: the Khronos glTF-Validator (node) and three.js in headless chromium (WebGL2 on
SwiftShader), both from tools/gltf/node_modules (``npm ci`` in scripts/system-deps.sh).
Skipped where node, the npm packages or the browser are missing, except in CI
(TEXGEN_REQUIRE_BROWSER)."""

from __future__ import annotations

import base64
import functools
import http.server
import json
import shutil
import subprocess
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.browser.driver import require, start_chrome
from tests.gltf.scenes import read_rgba8

TOOLS = Path(__file__).resolve().parents[2] / "tools" / "gltf"

Validate = Callable[[Path], dict[str, Any]]
Render = Callable[[Path, int, int, float], np.ndarray]


def _need_tools() -> str:
    node = shutil.which("node")
    if node is None:
        require("node is not installed (scripts/system-deps.sh)")
    for package in ("gltf-validator", "three", "@needle-tools/three-animation-pointer"):
        if not (TOOLS / "node_modules" / package / "package.json").is_file():
            require(f"tools/gltf/node_modules lacks {package}: run scripts/system-deps.sh")
    assert node is not None
    return node


def validate_many(paths: list[Path]) -> list[dict[str, Any]]:
    """The validator's report of each glb (one node process for all): errors, warnings,
    infos and their messages."""
    node = _need_tools()
    out = subprocess.run(
        [node, str(TOOLS / "validate.mjs"), *map(str, paths)],
        check=True, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    return [json.loads(line) for line in out.stdout.splitlines()]


@pytest.fixture(scope="session")
def validate() -> Validate:
    """The validator's report of one glb."""
    _need_tools()
    return lambda path: validate_many([path])[0]


def assert_valid(report: dict[str, Any]) -> None:
    """No error and no warning (infos, such as a texture no material uses, are allowed)."""
    bad = [m for m in report["messages"] if m["severity"] in ("error", "warning")]
    assert report["errors"] == 0 and report["warnings"] == 0, bad


class _Files(http.server.SimpleHTTPRequestHandler):
    """tools/gltf/ at /, and the glbs under test at /files/."""

    def __init__(self, *args: Any, files: Path, **kwargs: Any) -> None:
        self.files = files
        super().__init__(*args, directory=str(TOOLS), **kwargs)

    def translate_path(self, path: str) -> str:
        if path.startswith("/files/"):
            return str(self.files / Path(path.split("?")[0]).name)
        return super().translate_path(path)

    def log_message(self, format: str, *args: Any) -> None:
        pass


@pytest.fixture(scope="session")
def three(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Render]:
    """three.js' rendering of a glb from its camera at a frame size and time, RGBA8 (h, w, 4),
    row 0 at the top."""
    _need_tools()
    files = tmp_path_factory.mktemp("glb-served")
    handler = functools.partial(_Files, files=files)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    driver = start_chrome(tmp_path_factory.mktemp("chrome-webgl"), webgl=True, size="800,800")
    base = f"http://127.0.0.1:{server.server_address[1]}"
    driver.get(base + "/harness/index.html")
    for _ in range(100):
        if driver.execute_script("return window.harnessReady === true"):
            break
        threading.Event().wait(0.1)
    else:
        logs = driver.get_log("browser")
        raise AssertionError(f"the harness did not load: {logs}")
    count = [0]

    def render(path: Path, width: int, height: int, time: float = 0.0) -> np.ndarray:
        count[0] += 1
        name = f"{count[0]}-{path.name}"
        shutil.copyfile(path, files / name)
        url = driver.execute_async_script(
            "const done = arguments[arguments.length - 1];"
            "window.renderGlb(arguments[0], arguments[1], arguments[2], arguments[3])"
            ".then(done, (e) => done('error: ' + e.stack));",
            f"/files/{name}", width, height, time,
        )  # fmt: skip
        assert url.startswith("data:image/png;base64,"), url
        png = files / f"{name}.png"
        png.write_bytes(base64.b64decode(url.split(",", 1)[1]))
        pixels = read_rgba8(png)
        assert pixels.shape == (height, width, 4), pixels.shape
        return pixels

    yield render
    driver.quit()
    server.shutdown()
    server.server_close()
