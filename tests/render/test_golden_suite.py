"""Texgen's own golden images are a render-test suite (DESIGN §25): tests/render/golden,
run here by ``texgen test`` as CI runs it — a subprocess, the JUnit file read back. The
tolerances are the suite's ``expect`` in each case (abs, a pixel fails over 0.006 — more
than one 8-bit step — and a case over 0.5 % of its pixels; every pixel compared). Refresh
the references with ``python -m service.cli test tests/render/golden --update failed``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from junitparser import JUnitXml

GOLDEN = Path(__file__).parent / "golden"
ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.gl
@pytest.mark.assets
def test_the_golden_suite_passes(assets: Path, tmp_path: Path) -> None:
    del assets  # the cases name ../shared/assets files
    junit = tmp_path / "golden.xml"
    cmd = [sys.executable, "-m", "service.cli", "test", str(GOLDEN), "--junit", str(junit)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    (suite,) = list(JUnitXml.fromfile(str(junit)))
    expected = sorted(
        (case.stem, f"frame_{k:04d}")
        for case in GOLDEN.glob("*.json")
        for k in range(len(json.loads(case.read_text()).get("frames", {}).get("times", [0])))
    )
    assert suite.name == "golden" and suite.failures == 0 and suite.errors == 0
    assert sorted((tc.classname, tc.name) for tc in suite) == expected
    assert len(expected) == 11
    for case in GOLDEN.glob("*.json"):  # the tolerances the golden test had, stated once
        assert json.loads(case.read_text())["expect"] == {
            "metric": "abs", "fail": 0.006, "fail_percent": 0.5, "region": "all",
        }  # fmt: skip
