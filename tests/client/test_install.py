"""The client on a machine without the renderer: its wheel builds, and a fresh virtual
environment (no system site-packages) with only that wheel and its two dependencies
imports it — without GL, numpy, OpenImageIO, ``renderer`` or ``service``."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

CLIENT = Path(__file__).resolve().parents[2] / "clients" / "python"
ABSENT = ("moderngl", "numpy", "OpenImageIO", "renderer", "service")
PROBE = f"""
import importlib.util, json, sys
import texgen_client
from texgen_client import Client, AsyncClient, verify_webhook
found = {{m: importlib.util.find_spec(m) is not None for m in {ABSENT!r}}}
loaded = sorted(m for m in sys.modules if m.split(".")[0] in {ABSENT!r})
print(json.dumps({{"version": texgen_client.__version__, "found": found, "loaded": loaded,
                  "file": texgen_client.__file__}}))
"""


def test_wheel_installs_alone_in_a_fresh_venv(tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(CLIENT)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    (wheel,) = wheels.glob("texgen_client-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "texgen_client/py.typed" in names
    assert not any(n.startswith(("renderer/", "service/")) for n in names)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", str(wheel)]
    subprocess.run(pip, check=True, capture_output=True, timeout=300)
    out = subprocess.run(
        [str(py), "-c", PROBE], check=True, capture_output=True, text=True, cwd=tmp_path
    )  # not the checkout: its renderer/ and service/ would be on the path
    probe = json.loads(out.stdout)
    assert probe["file"].startswith(str(venv)), probe  # the wheel's copy, not this checkout's
    assert probe["version"] == wheel.name.split("-")[1]
    assert probe["found"] == dict.fromkeys(ABSENT, False), probe
    assert probe["loaded"] == []
    script = subprocess.run(
        [str(venv / "bin" / "texgen-client"), "wait", "--help"], capture_output=True, text=True
    )
    assert script.returncode == 0 and "--timeout" in script.stdout


def test_the_client_needs_no_python_newer_than_3_9(tmp_path: Path) -> None:
    """vermin finds the oldest Python each construct and library call needs (this machine
    has no 3.9 to run it on); a ``match`` statement, say, fails here."""
    vermin = Path(sys.executable).parent / "vermin"  # the dev dependency's script
    cmd = [str(vermin), "-t=3.9-", "--violations", "--no-tips", "-q"]
    done = subprocess.run([*cmd, str(CLIENT / "src")], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    planted = tmp_path / "newer.py"
    planted.write_text("def f(x):\n    match x:\n        case 1:\n            return 1\n")
    assert subprocess.run([*cmd, str(planted)], capture_output=True).returncode != 0
