"""UV unwrapping with xatlas for meshes that have no uvs (``mesh.uvs: "generate"``, DESIGN
§14). xatlas cuts the surface into charts and packs them into [0, 1]²; vertices on a chart's
seam are split, so the unwrapped mesh has more vertices than the one loaded, and every export
(coordinates, glb) follows its vertex order (``renderer.meshes.unwrapped`` builds that mesh).

Arrays in, arrays out: this room knows nothing of ``Mesh`` (which imports it)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

ATLAS_RESOLUTION = 1024
"""The atlas xatlas packs for: charts are kept ``ATLAS_PADDING`` of its texels apart, so a
bake of this size or more has gutters of at least that many texels between charts."""
ATLAS_PADDING = 4


class Atlas(NamedTuple):
    """xatlas's answer: for each new vertex the loaded vertex it came from, the triangles
    over the new vertices, and each new vertex's uv (t up, like every uv here)."""

    source: NDArray[np.int64]  # (n,)
    indices: NDArray[np.int32]  # (m, 3)
    uvs: NDArray[np.float64]  # (n, 2)


def unwrap(positions: NDArray[np.float64], indices: NDArray[np.int32]) -> Atlas:
    """The atlas xatlas packs for the triangles ``indices`` over ``positions`` (n, 3)."""
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(
        np.ascontiguousarray(positions, dtype=np.float32),
        np.ascontiguousarray(indices, dtype=np.uint32),
    )
    charts = xatlas.ChartOptions()
    pack = xatlas.PackOptions()
    pack.resolution = ATLAS_RESOLUTION
    pack.padding = ATLAS_PADDING
    atlas.generate(charts, pack)
    vmap, new_indices, uvs = atlas[0]
    return Atlas(
        np.asarray(vmap, dtype=np.int64),
        np.asarray(new_indices, dtype=np.int32),
        np.asarray(uvs, dtype=np.float64),
    )
