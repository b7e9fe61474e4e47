"""The renderer's rooms import downward only: no import circle runs through the coordinate
export (``renderer.export`` and its glb writer), ``renderer.inputs``, ``renderer.meshes`` or
``renderer.unwrap``. Every import counts — at the top, inside a function, or under
``TYPE_CHECKING`` — as in the source, read with ``ast`` (nothing is imported)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
UNTIED = ("renderer.export", "renderer.inputs", "renderer.meshes", "renderer.unwrap")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def import_graph(package: str = "renderer") -> dict[str, set[str]]:
    """Each module of ``package`` → the modules of ``package`` it names in an import."""
    files = {module_name(p): p for p in (ROOT / package).rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                edges.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative: from the module's own package
                    here = name.split(".") if is_package else name.split(".")[:-1]
                    here = here[: len(here) - node.level + 1]
                    base = ".".join([*here, base] if base else here)
                for a in node.names:  # a submodule by name, else the module it is in
                    edges.add(f"{base}.{a.name}" if f"{base}.{a.name}" in files else base)
        graph[name] = {e for e in edges if e in files and e != name}
    return graph


def circles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = set()
            while True:
                w = stack.pop()
                part.add(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(part)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def in_rooms(module: str) -> bool:
    return any(module == r or module.startswith(r + ".") for r in UNTIED)


def test_no_import_circle_runs_through_the_export_inputs_meshes_or_unwrap() -> None:
    tied = [sorted(c) for c in circles(import_graph()) if any(in_rooms(m) for m in c)]
    assert tied == []


def test_the_graph_sees_a_circle() -> None:
    """The check itself: a circle through a function-level and a ``TYPE_CHECKING`` import."""
    graph = import_graph()
    assert "renderer.export.glb.materials" in graph["renderer.export.glb"]
    graph["renderer.unwrap"] = graph["renderer.unwrap"] | {"renderer.meshes"}
    assert [sorted(c) for c in circles(graph)].count(["renderer.meshes", "renderer.unwrap"]) == 1


START_UP = """
import sys
import renderer.render, renderer.cli, service.cli
from renderer.meshes import mesh_from_bytes
from schemas import DEFAULT_LIMITS
obj = b"v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nvt 0 0\\nvt 1 0\\nvt 0 1\\nf 1/1 2/2 3/3\\n"
mesh_from_bytes(obj, "obj", "/mesh/data", DEFAULT_LIMITS)
print(" ".join(m for m in ("trimesh", "pygltflib", "scipy", "pxr") if m in sys.modules))
"""


def test_a_job_starts_without_trimesh_or_pygltflib() -> None:
    """Start-up (DESIGN §22): ``texgen render``'s modules and a plain OBJ load import
    neither trimesh (≈ 0.4–1 s), pygltflib (≈ 60 ms) nor pxr (≈ 0.35 s): each loads when a
    job needs it."""
    out = subprocess.run(
        [sys.executable, "-c", START_UP], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.split() == []
