"""``texgen submit`` against a real server: progress from SSE, then every result downloaded."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.api.conftest import scene
from tests.api.server import Server

pytestmark = pytest.mark.gl


def submit(server: Server, doc: dict, out: Path) -> subprocess.CompletedProcess[str]:  # type: ignore[type-arg]
    path = out.parent / f"{out.name}.json"
    path.write_text(json.dumps(doc))
    cmd = [sys.executable, "-m", "service.cli", "submit", str(path), "--server", server.url]
    return subprocess.run([*cmd, "-o", str(out)], capture_output=True, text=True, timeout=120)


def test_submit_downloads_frames_coordinates_and_report(server: Server, tmp_path: Path) -> None:
    out = tmp_path / "out"
    r = submit(server, scene(), out)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "frame_0000.exr",
        "frame_0000.png",
        "frame_0001.exr",
        "frame_0001.png",
        "report.json",
        "texcoords.npz",
    ]
    assert (out / "frame_0001.png").read_bytes().startswith(b"\x89PNG")
    assert json.loads((out / "report.json").read_text())["frames"]["requested"] == 2
    assert "succeeded in 1 attempt(s)" in r.stderr


def test_submit_invalid_scene_exits_2_with_pointer(server: Server, tmp_path: Path) -> None:
    r = submit(server, scene(output={"width": -4}), tmp_path / "bad")
    assert r.returncode == 2
    assert "error: /output/width:" in r.stderr
    assert not (tmp_path / "bad").exists()


def test_submit_unreachable_server_exits_1(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scene()))
    cmd = [
        sys.executable,
        "-m",
        "service.cli",
        "submit",
        str(path),
        "--server",
        "http://127.0.0.1:9",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and r.stderr.startswith("error: ConnectError")
