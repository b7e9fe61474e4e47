"""texcoords.json (DESIGN §4), streamed a chunk of rows at a time."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from renderer.export.coords import LayerCoords

F64 = NDArray[np.float64]

ROWS_PER_CHUNK = 1 << 15


def _compact(value: object) -> str:
    return json.dumps(value, separators=(",", ":"))


def _rows(f: TextIO, array: NDArray[np.generic]) -> None:
    """A JSON array of ``array``'s rows, written a chunk of rows at a time (the same text as
    ``json.dumps(array.tolist())`` with compact separators, without the whole list)."""
    f.write("[")
    for start in range(0, len(array), ROWS_PER_CHUNK):
        if start:
            f.write(",")
        f.write(_compact(array[start : start + ROWS_PER_CHUNK].tolist())[1:-1])
    f.write("]")


def write_json(
    path: Path,
    positions: F64,
    times: list[float],
    layers: list[LayerCoords],
    *,
    mesh: dict[str, NDArray[np.generic]] | None = None,
) -> None:
    """texcoords.json, streamed: each array goes out in chunks of rows, so the file never
    exists as one Python list (DESIGN §4: positions, times, and per layer its index, effect,
    components, coords per frame and valid per frame; compact separators). ``mesh``: as for
    ``write_npz``, after ``positions``."""
    with open(path, "w") as f:
        f.write('{"positions":')
        _rows(f, np.asarray(positions, dtype=np.float64))
        for name, array in (mesh or {}).items():
            f.write(f',"{name}":')
            _rows(f, array)
        f.write(',"times":' + _compact([float(t) for t in times]))
        f.write(',"layers":[')
        for k, lc in enumerate(layers):
            head = {"index": lc.index, "effect": lc.effect, "components": list(lc.components)}
            f.write(("," if k else "") + _compact(head)[:-1])
            for name, per_frame in (("coords", lc.coords), ("valid", lc.valid)):
                f.write(f',"{name}":[')
                for i, frame in enumerate(per_frame):
                    if i:
                        f.write(",")
                    _rows(f, frame)
                f.write("]")
            f.write("}")
        f.write("]}")
