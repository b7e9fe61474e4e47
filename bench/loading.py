"""Mesh loading per file format (DESIGN §17, issue 13): the time ``renderer.meshes``
takes to load a sphere of ~100k and ~1M triangles from each format's bytes (trimesh,
``process=False``), and the bytes themselves. Medians of ``--runs``.

    .venv/bin/python bench/loading.py [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

FORMATS = ("obj", "glb", "ply", "stl", "off")


def main() -> None:
    import trimesh

    from renderer.meshes import builtin_mesh, mesh_from_bytes
    from schemas import Limits
    from schemas.mesh import BuiltinMesh

    LIMITS = Limits(vertices=4_000_000)  # STL stores 3 vertices a triangle
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    print("| triangles | format | MB | load ms | ms per 100k triangles |\n|---|---|---|---|---|")
    for s in (40, 125):  # 64 s² triangles: 102400 and 1000000
        m = builtin_mesh(BuiltinMesh(builtin="sphere", subdivisions=s))
        tm = trimesh.Trimesh(
            m.positions,
            m.indices,
            vertex_normals=m.normals,
            visual=trimesh.visual.TextureVisuals(uv=m.uvs),
            process=False,
        )
        for fmt in FORMATS:
            data = tm.export(file_type=fmt)
            blob = data.encode() if isinstance(data, str) else bytes(data)
            times = []
            for _ in range(args.runs):
                t0 = time.perf_counter()
                mesh_from_bytes(blob, fmt, "/mesh/data", LIMITS)
                times.append((time.perf_counter() - t0) * 1e3)
            ms = statistics.median(times)
            tris = len(m.indices)
            print(f"| {tris} | {fmt} | {len(blob) / 1e6:.1f} | {ms:.0f} | {ms * 1e5 / tris:.0f} |")


if __name__ == "__main__":
    main()
