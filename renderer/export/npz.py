"""texcoords.npz (DESIGN §4): positions, times, and per layer its coordinates and validity."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from renderer.export.coords import LayerCoords

F64 = NDArray[np.float64]


def write_npz(
    path: Path,
    positions: F64,
    times: list[float],
    layers: list[LayerCoords],
    *,
    compress: bool = False,
    mesh: dict[str, NDArray[np.generic]] | None = None,
) -> None:
    """texcoords.npz; ``mesh``: arrays of a mesh that is not the one the scene gave (its
    generated ``uvs`` and the ``indices`` of its split vertices, DESIGN §14)."""
    arrays: dict[str, NDArray[np.generic]] = {
        "positions": np.asarray(positions, dtype=np.float64),
        "times": np.asarray(times, dtype=np.float64),
        **(mesh or {}),
    }
    for lc in layers:
        start = 0
        for suffix, count in lc.parts:  # e.g. an environment layer's directions and map
            arrays[f"layer{lc.index}{suffix}"] = lc.coords[..., start : start + count]
            start += count
        arrays[f"layer{lc.index}_valid"] = lc.valid
    save = np.savez_compressed if compress else np.savez
    with open(path, "wb") as f:
        save(f, **arrays)  # type: ignore[arg-type]
