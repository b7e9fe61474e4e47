"""The package as pip installs it (not the editable tree) holds every file the renderer reads
at run time — the GLSL templates, each effect's GLSL, the example scenes — because
``[tool.setuptools.package-data]`` names them (setuptools globs each pattern from the package
directory, not recursively: a new folder needs its own pattern)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

RUNTIME = {
    "renderer": ("glsl/**/*.glsl", "examples/*.json"),
    "service": ("playground/*",),
}


@pytest.mark.parametrize("name", sorted(RUNTIME))
def test_package_data_names_every_runtime_file(name: str) -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"][name]
    package = ROOT / name
    shipped = {p for pattern in patterns for p in package.glob(pattern)}
    needed = {p for pattern in RUNTIME[name] for p in package.glob(pattern) if p.is_file()}
    assert needed
    assert sorted(str(p.relative_to(package)) for p in needed - shipped) == []
