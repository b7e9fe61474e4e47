"""The package as it is built (not the editable tree) holds every file the renderer and the
service read at run time — the GLSL templates, each effect's GLSL, the example scenes, the
playground's static files, in any folder below them — because
``[tool.setuptools.package-data]`` names them.

The source distribution is built from a copy of the tree by setuptools' own PEP 517 back-end
(the one ``pyproject.toml`` names, from this environment: no index is asked), and its file
list is read. The sdist carries exactly the package data that the wheel built from it gets
(setuptools adds both from the same ``build_py`` file list), so a pattern that misses a file
misses it here; the wheel itself is not built because that needs the ``wheel`` package, which
this environment's setuptools lacks."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

RUNTIME = {  # what each package reads at run time, wherever below these folders it lies
    "renderer": ("glsl/**/*", "examples/**/*"),
    "service": ("api/playground/**/*",),
}
JUNK = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build")


@pytest.fixture(scope="module")
def sdist_files(tmp_path_factory: pytest.TempPathFactory) -> set[str]:
    """Every path in the sdist of this tree, relative to its top folder."""
    src = tmp_path_factory.mktemp("src")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for pattern in config["tool"]["setuptools"]["packages"]["find"]["include"]:
        top = pattern.rstrip("*")
        shutil.copytree(ROOT / top, src / top, ignore=JUNK)
    out = tmp_path_factory.mktemp("dist")
    build = "from setuptools import build_meta; print(build_meta.build_sdist(sys.argv[1]))"
    r = subprocess.run(
        [sys.executable, "-c", f"import sys; {build}", str(out)],
        cwd=src,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    with tarfile.open(out / r.stdout.strip().splitlines()[-1]) as tar:
        names = tar.getnames()
    return {name.split("/", 1)[1] for name in names if "/" in name}


@pytest.mark.parametrize("name", sorted(RUNTIME))
def test_the_built_package_holds_every_runtime_file(name: str, sdist_files: set[str]) -> None:
    package = ROOT / name
    needed = {
        str(p.relative_to(ROOT))
        for pattern in RUNTIME[name]
        for p in package.glob(pattern)
        if p.is_file() and "__pycache__" not in p.parts
    }
    assert needed
    assert sorted(needed - sdist_files) == []
    assert f"{name}/__init__.py" in sdist_files
