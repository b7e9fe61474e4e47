"""Texture coordinates per layer and per vertex (numpy only), and their files (DESIGN §4):
``texcoords.npz`` (``npz``) and ``texcoords.json`` (``json``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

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


from renderer.export.json import write_json  # noqa: E402
from renderer.export.npz import write_npz  # noqa: E402

__all__ = ["LayerCoords", "compute", "export_bytes", "write_json", "write_npz"]
