"""Meshes with known geometry for tests and benchmarks (not the product)."""

from __future__ import annotations

from typing import Any

import numpy as np


def sphere_over_plane(
    centre: tuple[float, float, float], radius: float, *, half: float = 2.0, n: int = 41
) -> dict[str, Any]:
    """An inline mesh: the plane y = 0 over [−half, half]² as an n × n vertex grid (its
    vertices first, row by row along +z, normals +y by its winding), and an icosphere
    (subdivisions 4) of ``radius`` at ``centre``."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    g = np.linspace(-half, half, n)
    plane = np.array([[x, 0.0, z] for z in g for x in g])
    cells = [(r * n + c) for r in range(n - 1) for c in range(n - 1)]
    tris = [(a, a + n, a + 1) for a in cells] + [(a + 1, a + n, a + n + 1) for a in cells]
    return {
        "positions": np.vstack([plane, ico.vertices + np.asarray(centre)]).tolist(),
        "indices": np.vstack([np.array(tris), ico.faces + len(plane)]).tolist(),
    }
