"""UV unwrapping with xatlas for meshes that have no uvs (``mesh.uvs: "generate"``, DESIGN
§14). xatlas cuts the surface into charts and packs them into [0, 1]²; vertices on a chart's
seam are split, so the unwrapped mesh has more vertices than the one loaded, and every export
(coordinates, glb) follows its vertex order."""

from __future__ import annotations

import numpy as np

from renderer.meshes import Mesh

ATLAS_RESOLUTION = 1024
"""The atlas xatlas packs for: charts are kept ``ATLAS_PADDING`` of its texels apart, so a
bake of this size or more has gutters of at least that many texels between charts."""
ATLAS_PADDING = 4


def unwrap(mesh: Mesh) -> Mesh:
    """``mesh`` with xatlas's uvs (t up, like every uv here), its vertices split on the seams
    (positions, normals copied from the vertex each new one came from)."""
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(
        np.ascontiguousarray(mesh.positions, dtype=np.float32),
        np.ascontiguousarray(mesh.indices, dtype=np.uint32),
    )
    charts = xatlas.ChartOptions()
    pack = xatlas.PackOptions()
    pack.resolution = ATLAS_RESOLUTION
    pack.padding = ATLAS_PADDING
    atlas.generate(charts, pack)
    vmap, indices, uvs = atlas[0]
    src = np.asarray(vmap, dtype=np.int64)
    return Mesh(
        positions=np.ascontiguousarray(mesh.positions[src]),
        normals=np.ascontiguousarray(mesh.normals[src]),
        uvs=np.asarray(uvs, dtype=np.float64),
        indices=np.asarray(indices, dtype=np.int32),
        normals_computed=mesh.normals_computed,
        uvs_generated=True,
    )
