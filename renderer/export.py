"""Texture coordinates per layer and per vertex (numpy only), and their files (DESIGN §4)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from renderer.effects.registry import effect_of
from renderer.env import Env
from schemas.layers import LayerBase

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class LayerCoords:
    index: int
    effect: str
    components: tuple[str, ...]
    coords: NDArray[np.generic]  # (F_i, V, C), float64 or float32
    valid: NDArray[np.bool_]  # (F_i, V)


def export_bytes(vertices: int, layers: Sequence[LayerBase], frames: int, precision: str) -> int:
    """The size of the coordinate arrays an export would hold, known before computing them."""
    item = 8 if precision == "f64" else 4
    total = vertices * 3 * 8 + frames * 8
    for layer in layers:
        f = frames if layer.animated() else 1
        total += f * vertices * (len(effect_of(layer).components) * item + 1)
    return total


def compute(
    layers: Sequence[LayerBase],
    env: Env,
    times: list[float],
    precision: str,
    only: list[int] | None = None,
) -> list[LayerCoords]:
    """Coordinates of the chosen layers (all by default): one slice per frame time for an
    animated layer, one slice for a static one."""
    dtype = np.float64 if precision == "f64" else np.float32
    out = []
    for i, layer in enumerate(layers):
        if only is not None and i not in only:
            continue
        effect = effect_of(layer)
        ts = times if layer.animated() else times[:1]
        slices = [effect.coords(layer, env, env.vertices, t) for t in ts]
        if len(slices) == 1:  # a view, not a copy, of the one slice
            coords = slices[0][0][None].astype(dtype, copy=False)
            valid = slices[0][1][None]
        else:
            coords = np.stack([c for c, _ in slices]).astype(dtype, copy=False)
            valid = np.stack([v for _, v in slices])
        out.append(LayerCoords(i, effect.name, effect.components, coords, valid))
    return out


def write_npz(
    path: Path,
    positions: F64,
    times: list[float],
    layers: list[LayerCoords],
    *,
    compress: bool = False,
) -> None:
    arrays: dict[str, NDArray[np.generic]] = {
        "positions": np.asarray(positions, dtype=np.float64),
        "times": np.asarray(times, dtype=np.float64),
    }
    for lc in layers:
        arrays[f"layer{lc.index}"] = lc.coords
        arrays[f"layer{lc.index}_valid"] = lc.valid
    save = np.savez_compressed if compress else np.savez
    with open(path, "wb") as f:
        save(f, **arrays)  # type: ignore[arg-type]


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


def write_json(path: Path, positions: F64, times: list[float], layers: list[LayerCoords]) -> None:
    """texcoords.json, streamed: each array goes out in chunks of rows, so the file never
    exists as one Python list (DESIGN §4: positions, times, and per layer its index, effect,
    components, coords per frame and valid per frame; compact separators)."""
    with open(path, "w") as f:
        f.write('{"positions":')
        _rows(f, np.asarray(positions, dtype=np.float64))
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
