"""Schemathesis' own CLI against a real ``texgen serve`` (DESIGN §11): every check, every
phase (examples, coverage, fuzzing, stateful), a fixed seed and a bounded number of cases.
Any failure it reports fails this test, with its report in the assertion message.

It runs with a key of every scope against a server with API keys: the document declares the
bearer scheme on every /v1 operation, and schemathesis checks that a request without the key
is refused (``ignored_auth``). The server has tight limits (256² output, 8 frames, small
meshes and textures), so the schema-valid scenes schemathesis makes stay cheap to render.
``schemathesis.toml`` beside this file says which 422s a schema-valid scene may get (the
rules a JSON Schema cannot state) and that an upload may meet a quota; nothing else is tuned.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.api.conftest import TIGHT
from tests.api.server import Server
from tests.keys import create_key

pytestmark = pytest.mark.gl

CONFIG = Path(__file__).with_name("schemathesis.toml")
SEED = 20261215
CASES_PER_OPERATION = 25


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The tight server with API keys (DESIGN §18), and a rate high enough that the run's
    thousands of requests are never rate-limited (the 429 itself is tested elsewhere)."""
    keyed = {**TIGHT, "auth": "keys", "rate_per_s": 1e6, "rate_burst": 10**6}
    srv = Server(tmp_path_factory.mktemp("st-cli"), **keyed).start()
    yield srv
    srv.stop()


def test_schemathesis_cli_finds_no_failure(live: Server, tmp_path: Path) -> None:
    st = Path(sys.executable).with_name("st")
    scopes = ("jobs:read", "jobs:write", "assets:write", "webhooks", "admin")
    key = create_key(["--data-dir", str(live.data_dir)], "schemathesis", *scopes)["key"]
    cmd = [
        str(st),
        "--config-file",
        str(CONFIG),
        "--no-color",
        "run",
        f"{live.url}/openapi.json",
        "--checks",
        "all",
        "--phases",
        "examples,coverage,fuzzing,stateful",
        "--seed",
        str(SEED),
        "--header",
        f"Authorization: Bearer {key}",
        "--max-examples",
        str(CASES_PER_OPERATION),
        "--workers",
        "1",
        "--request-timeout",
        "60",
        "--generation-database",
        "none",
        "--report",
        "junit",
        "--report-dir",
        str(tmp_path),
    ]
    env = {**os.environ, "NO_COLOR": "1"}
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env, cwd=tmp_path)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out[-12000:]
    summary = out[out.rfind("SUMMARY") :]
    assert "Failures:" not in summary, out[-12000:]
    for phase in ("Examples", "Coverage", "Fuzzing", "Stateful"):
        assert f"✅ {phase}" in summary, summary
    generated = int(summary.split("Test cases:")[1].split("generated")[0].strip())
    assert generated >= 500, summary  # bounded, but not trivially small
