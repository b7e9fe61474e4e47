"""The service's layout (DESIGN §23): one axis per level, every import pointing down, FastAPI
only at the top, small files and functions.

Levels, highest first: ``app`` / ``cli`` (they compose the rest) → ``api`` (the only package
that imports FastAPI or Starlette) → ``backend.embedded`` and ``backend.distributed`` (the
implementations) → ``webhooks`` → ``jobs`` → ``files`` and ``backend`` (the protocols and
rows) → ``core``. A module may import its own package and anything on a lower level, never a
package beside it on its own level or above it. Every import counts — at the top of a module,
inside a function, under ``TYPE_CHECKING`` — since each is a dependency."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SERVICE = ROOT / "service"
RANK = {
    "core": 0,
    "files": 1,
    "backend": 1,  # backend/__init__, protocols, rows
    "jobs": 2,
    "webhooks": 3,
    "backend.embedded": 4,
    "backend.distributed": 4,
    "api": 5,
    "app": 6,
    "cli": 7,
    "rendertests": 6,  # texgen test (DESIGN §25): a client of the renderer and the API
}
WEB = ("fastapi", "starlette", "uvicorn", "sse_starlette")
"""The web framework, its server and its add-ons: ``api`` (and the composition root) only."""
MAY_IMPORT_WEB = {"api", "app", "cli"}
MAX_LINES, MAX_FUNCTION = 400, 60


def group(module: str) -> str:
    """The level a module of the service belongs to (``service.backend.embedded.pool`` →
    ``backend.embedded``; the package ``service`` itself is a leaf)."""
    parts = module.split(".")[1:]
    if parts[:1] == ["backend"] and parts[1:2] in (["embedded"], ["distributed"]):
        return f"backend.{parts[1]}"
    return parts[0] if parts else "core"


def module_of(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in the file, ``from service import x`` as
    ``service.x``, relative imports resolved."""
    out = []
    here = module_of(path, root).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package[: len(package) - node.level + 1]
                base = ".".join([*up, *([base] if base else [])])
            if base == "service" or not node.module:
                out += [(node.lineno, f"{base}.{a.name}") for a in node.names]
            else:
                out.append((node.lineno, base))
    return out


def violations(root: Path) -> list[str]:
    """Every import in the tree under ``root`` (a ``service`` package) that points up or
    sideways, and every web-framework import outside ``api``, ``app`` and ``cli``."""
    bad = []
    files = sorted(root.rglob("*.py"))
    assert files, f"no modules under {root}"
    for path in files:
        mine = group(module_of(path, root))
        where = path.relative_to(root.parent)
        for line, target in imports(path, root):
            top = target.split(".")[0]
            if top in WEB and mine not in MAY_IMPORT_WEB:
                bad.append(f"{where}:{line} ({mine}) imports {target}: FastAPI is api's")
            if top != "service":
                continue
            theirs = group(target)
            if theirs != mine and RANK[theirs] >= RANK[mine]:
                bad.append(f"{where}:{line} ({mine}) imports {target} ({theirs})")
    return bad


def test_every_import_points_down() -> None:
    assert violations(SERVICE) == []


def test_every_level_is_known() -> None:
    """A new package under service/ gets a level here before it can hold code."""
    found = {group(module_of(p, SERVICE)) for p in SERVICE.rglob("*.py")}
    assert found <= set(RANK), found - set(RANK)
    assert found == set(RANK)


@pytest.mark.parametrize(
    ("where", "line", "caught"),
    [
        ("jobs/submit.py", "from service.api.deps import Svc", "(jobs) imports service.api.deps"),
        ("core/logs.py", "from service.files import results", "(core) imports service.files"),
        ("files/results.py", "import service.backend.rows", "(files) imports service.backend"),
        (
            "backend/embedded/pool.py",
            "from service.backend.distributed import store",
            "(backend.embedded) imports service.backend.distributed",
        ),
        ("webhooks/sender.py", "from fastapi import Request", "FastAPI is api's"),
        ("jobs/sweeps.py", "from . import context", None),  # its own package: allowed
        ("jobs/sweeps.py", "from ..webhooks import sender", "(jobs) imports service.webhooks"),
        ("api/deps.py", "from service.core import logs", None),
    ],
)
def test_a_planted_import_is_caught(
    tmp_path: Path, where: str, line: str, caught: str | None
) -> None:
    """The check itself: a copy of the tree with one import planted in a function."""
    tree = tmp_path / "service"
    for path in SERVICE.rglob("*.py"):
        copy = tree / path.relative_to(SERVICE)
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text(path.read_text())
    target = tree / where
    target.write_text(target.read_text() + f"\n\ndef _planted() -> None:\n    {line}\n")
    bad = violations(tree)
    if caught is None:
        assert bad == []
    else:
        assert len(bad) == 1 and caught in bad[0], bad


def test_workers_never_load_the_web_framework() -> None:
    """A GL worker's closure (the embedded pool's child: ``service.cli`` as its main module,
    then ``backend.embedded.worker``) and a Celery worker's (``backend.distributed.tasks``),
    imported in a fresh interpreter, hold no FastAPI, Starlette or uvicorn."""
    entries = (
        "service.cli",
        "service.backend.embedded.worker",
        "service.backend.distributed.tasks",
    )
    code = (
        "import importlib, sys\n"
        f"for name in {entries!r}:\n"
        "    importlib.import_module(name)\n"
        f"print(sorted({{m for m in sys.modules if m.split('.')[0] in {WEB!r}}}))\n"
        "print(len([m for m in sys.modules if m.startswith('service.')]))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr[-2000:]
    web, loaded = r.stdout.split("\n")[:2]
    assert web == "[]"
    assert int(loaded) > 10  # the entry points did import the service


def test_every_folder_is_a_package() -> None:
    """Every folder of modules is a regular package: the images install the tree with
    ``packages.find`` (include ``service*``), and a package's ``__init__`` keeps it one."""
    folders = {p.parent for p in SERVICE.rglob("*.py")}
    assert len(folders) >= 8
    assert [str(f) for f in folders if not (f / "__init__.py").is_file()] == []


def test_files_and_functions_are_small() -> None:
    files = sorted(SERVICE.rglob("*.py"))
    assert len(files) > 40
    long_files = [
        f"{p.relative_to(ROOT)}: {n} lines"
        for p in files
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    ]
    long_functions = [
        f"{p.relative_to(ROOT)}:{node.lineno} {node.name}: {n} lines"
        for p in files
        for node in ast.walk(ast.parse(p.read_text()))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and (n := (node.end_lineno or node.lineno) - node.lineno + 1) > MAX_FUNCTION
    ]
    assert long_files == []
    assert long_functions == []


def test_redis_keys_live_in_the_distributed_store() -> None:
    """Only the distributed store (its store, schema, claims, tenants and webhooks modules)
    spells a ``texgen:`` key of Redis's layout."""
    store = SERVICE / "backend" / "distributed"
    allowed = {store / f"{m}.py" for m in ("store", "schema", "claims", "tenants", "webhooks")}
    bad = []
    for path in sorted(SERVICE.rglob("*.py")):
        if path in allowed:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                text = node.value
            elif isinstance(node, ast.JoinedStr):
                text = "".join(
                    v.value for v in node.values if isinstance(v, ast.Constant) and v.value
                )
            else:
                continue
            if "texgen:" in text and not text.startswith(("urn:texgen:", "texgen: ")):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {text[:40]!r}")
    assert bad == []
