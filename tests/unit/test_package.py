"""The package as pip installs it (not the editable tree) holds every file the renderer reads
at run time — the GLSL templates, each effect's GLSL, the example scenes — because
``[tool.setuptools.package-data]`` names them (setuptools globs each pattern from the package
directory, not recursively: a new folder needs its own pattern)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUNTIME = ("glsl/**/*.glsl", "examples/*.json")


def test_package_data_names_every_runtime_file() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["renderer"]
    package = ROOT / "renderer"
    shipped = {p for pattern in patterns for p in package.glob(pattern)}
    needed = {p for pattern in RUNTIME for p in package.glob(pattern)}
    assert any(p.parent.name == "effects" for p in needed)
    assert sorted(str(p.relative_to(package)) for p in needed - shipped) == []
