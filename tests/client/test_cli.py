"""``texgen-client wait|submit|download`` and ``texgen submit|wait`` (built on the client):
exit 0 succeeded, 1 failed or cancelled, 2 bad input or unknown job, 3 timed out."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.client.conftest import tiny
from tests.keys import ALL
from tests.queue.deploy import Deployment

pytestmark = pytest.mark.gl
COMMANDS = {
    "texgen-client": [sys.executable, "-m", "texgen_client.cli"],
    "texgen": [sys.executable, "-m", "service.cli"],
}


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Deployment, str]]:
    d = Deployment(tmp_path_factory.mktemp("cli"), auth="keys", result_cache=1)
    d.start()
    yield d, d.key("cli", *ALL)
    d.stop()


def run(cmd: str, *args: str, key: str, url: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "TEXGEN_URL": url, "TEXGEN_KEY": key}  # the flags' defaults
    return subprocess.run(
        [*COMMANDS[cmd], *args], capture_output=True, text=True, timeout=120, env=env
    )


def slow_job(d: Deployment, key: str) -> str:
    """A job that takes seconds (fault injection: 0.25 s a frame)."""
    scene = tiny(1, frames={"count": 24, "fps": 24})
    with d.client(key) as c:
        r = c.post("/v1/jobs", json=scene, headers={"x-texgen-fault": "slow"})
        assert r.status_code == 202, r.text
        return str(r.json()["id"])


@pytest.mark.parametrize("cmd", list(COMMANDS))
def test_wait_exit_codes(served: tuple[Deployment, str], cmd: str) -> None:
    d, key = served
    url = d.api.url
    job = slow_job(d, key)
    timed_out = run(cmd, "wait", job, "--timeout", "0.5", key=key, url=url)
    assert timed_out.returncode == 3, timed_out.stderr
    with d.client(key) as c:
        c.post(f"/v1/jobs/{job}/cancel")
    cancelled = run(cmd, "wait", job, key=key, url=url)
    assert cancelled.returncode == 1 and "cancelled" in cancelled.stderr
    assert run(cmd, "wait", "no-such-job", key=key, url=url).returncode == 2
    with d.client(key) as c:
        done = c.post("/v1/jobs", json=tiny(2)).json()["id"]
    ok = run(cmd, "wait", done, "--json", key=key, url=url)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["status"] == "succeeded"
    wrong_key = run(cmd, "wait", done, "--key", "tg_nope_nope", key=key, url=url)
    assert wrong_key.returncode == 1 and "401" in wrong_key.stderr


@pytest.mark.parametrize("cmd", list(COMMANDS))
def test_submit_says_when_the_cache_answered(
    served: tuple[Deployment, str], cmd: str, tmp_path: Path
) -> None:
    d, key = served
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(tiny(10 + len(cmd))))
    first = run(cmd, "submit", str(path), "-o", str(tmp_path / "a"), key=key, url=d.api.url)
    assert first.returncode == 0, first.stderr
    assert "succeeded in 1 attempt(s)" in first.stderr
    second = run(cmd, "submit", str(path), "-o", str(tmp_path / "b"), key=key, url=d.api.url)
    assert second.returncode == 0, second.stderr
    assert "answered from the cache" in second.stderr
    assert "0 attempt(s)" not in second.stderr
    source = first.stderr.split("job ", 1)[1].split()[0]
    assert f"job {source}" in second.stderr  # which job's results it was
    assert (tmp_path / "b" / "frame_0000.png").read_bytes() == (
        tmp_path / "a" / "frame_0000.png"
    ).read_bytes()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(tiny(output={"width": -4, "height": 16})))
    refused = run(cmd, "submit", str(bad), key=key, url=d.api.url)
    assert refused.returncode == 2 and "/output/width" in refused.stderr


def test_client_download_skips_current_files(
    served: tuple[Deployment, str], tmp_path: Path
) -> None:
    d, key = served
    with d.client(key) as c:
        job = c.post("/v1/jobs", json=tiny(3), params={"cache": "false"}).json()["id"]
    url = d.api.url
    assert run("texgen-client", "wait", job, "-q", key=key, url=url).returncode == 0
    out = str(tmp_path / "o")
    first = run("texgen-client", "download", job, "-o", out, key=key, url=url)
    assert first.returncode == 0 and "3 file(s) written" in first.stderr, first.stderr
    again = run("texgen-client", "download", job, "-o", out, key=key, url=url)
    assert "0 file(s) written, 3 already current" in again.stderr
    assert httpx.get(f"{url}/healthz").status_code == 200
