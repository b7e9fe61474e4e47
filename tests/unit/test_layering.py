"""Imports run one way (DESIGN §1, §10): schemas ← renderer ← service. ``testing`` (launchers,
fault injection) is not the product: the product reaches it only from inside a function, when
fault injection is on."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MAY_IMPORT = {
    "schemas": {"schemas"},
    "renderer": {"schemas", "renderer"},
    "service": {"schemas", "renderer", "service"},
    "testing": {"schemas", "renderer", "service", "testing"},
}
OURS = set(MAY_IMPORT) | {"tests", "bench"}


def top_level_imports(path: Path) -> list[tuple[int, str]]:
    """(line, top package) of the module-level imports of our packages (``TYPE_CHECKING``
    blocks included: they state a dependency too)."""
    out = []
    for node in ast.parse(path.read_text()).body:
        nodes = [node]
        if isinstance(node, ast.If):  # if TYPE_CHECKING: …
            nodes = node.body
        for n in nodes:
            names = []
            if isinstance(n, ast.Import):
                names = [a.name for a in n.names]
            elif isinstance(n, ast.ImportFrom) and n.module and not n.level:
                names = [n.module]
            out += [(n.lineno, name.split(".")[0]) for name in names]
    return [(line, top) for line, top in out if top in OURS]


@pytest.mark.parametrize("package", sorted(MAY_IMPORT))
def test_imports_run_one_way(package: str) -> None:
    bad = [
        f"{path.relative_to(ROOT)}:{line} imports {top}"
        for path in sorted((ROOT / package).rglob("*.py"))
        for line, top in top_level_imports(path)
        if top not in MAY_IMPORT[package]
    ]
    assert bad == []


def test_routes_never_import_routes() -> None:
    routers = sorted((ROOT / "service" / "api" / "routes").glob("*.py"))
    assert len(routers) > 5  # a glob that finds nothing would pass
    bad = []
    for path in routers:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (
                (node.module or "").startswith("service.api.routes") or node.level
            ):
                bad.append(f"{path.name}:{node.lineno} {node.module}")
    assert bad == []
