"""Texture coordinates per layer and per vertex (numpy only, DESIGN §4): which layers change
from frame to frame, the size of an export before it is computed, the coordinates themselves.
Every file of them (npz, json, glb) reads ``LayerCoords``."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from renderer.effects.registry import effect_of
from renderer.env import Env
from schemas.layers import LayerBase

F64 = NDArray[np.float64]

BLAS_THREADS = 1
"""BLAS threads while coordinates are computed. Every product here is (n, 4) × (4, k):
memory-bound, so more threads gain nothing, and where the cores are busy (llvmpipe's
threads, other jobs) OpenBLAS's spinning threads made ``texgen texcoords`` 2–3× slower
(bench/export.py). One thread gives the same bits: each row's dot product is the same
kernel, whichever thread runs it (tests/unit/test_export_speed.py)."""


@dataclass(frozen=True)
class LayerCoords:
    index: int
    effect: str
    components: tuple[str, ...]
    coords: NDArray[np.generic]  # (F_i, V, C), float64 or float32
    valid: NDArray[np.bool_]  # (F_i, V)
    parts: tuple[tuple[str, int], ...] = ()  # npz arrays (suffix, count); () = one, all C

    def __post_init__(self) -> None:
        if not self.parts:
            object.__setattr__(self, "parts", (("", len(self.components)),))


def per_frame(layer: LayerBase, orbit: bool) -> bool:
    """Whether a layer's coordinates change from frame to frame: it animates, or the camera
    orbits and the layer reads the view."""
    return layer.animated() or (orbit and effect_of(layer).view_dependent(layer))


def export_bytes(
    vertices: int, layers: Sequence[LayerBase], frames: int, precision: str, orbit: bool = False
) -> int:
    """The size of the coordinate arrays an export would hold, known before computing them."""
    item = 8 if precision == "f64" else 4
    total = vertices * 3 * 8 + frames * 8
    for layer in layers:
        f = frames if per_frame(layer, orbit) else 1
        total += f * vertices * (len(effect_of(layer).components) * item + 1)
    return total


def usd_bytes(vertices: int, layers: Sequence[LayerBase], frames: int, orbit: bool = False) -> int:
    """At most the float32 arrays a usdz or usda holds (DESIGN §26), known before writing it:
    points, normals and st, and per layer its baked or raw set — its default and one per
    frame where a turntable's camera moves it (a view-dependent layer), else the default (a
    layer on the mesh's own st has none: counted all the same). A moving texture matrix adds
    only its transform's time samples."""
    total = vertices * (3 + 3 + 2) * 4
    for layer in layers:
        effect = effect_of(layer)
        sets = 1 + frames if orbit and effect.view_dependent(layer) else 1
        total += sets * vertices * len(effect.components) * 4
    return total


def compute(
    layers: Sequence[LayerBase],
    env: Env,
    times: list[float],
    precision: str,
    only: list[int] | None = None,
    env_at: Callable[[int], Env] | None = None,
) -> list[LayerCoords]:
    """Coordinates of the chosen layers (all by default): one slice per frame for a layer
    whose coordinates change (``per_frame``), one slice for a static one. ``env_at`` gives a
    turntable's matrices at each frame (None: the camera does not move)."""
    with threadpool_limits(BLAS_THREADS, user_api="blas"):
        return _compute(layers, env, times, precision, only, env_at)


def _compute(
    layers: Sequence[LayerBase],
    env: Env,
    times: list[float],
    precision: str,
    only: list[int] | None,
    env_at: Callable[[int], Env] | None,
) -> list[LayerCoords]:
    dtype = np.float64 if precision == "f64" else np.float32
    out = []
    for i, layer in enumerate(layers):
        if only is not None and i not in only:
            continue
        effect = effect_of(layer)
        frames = range(len(times)) if per_frame(layer, env_at is not None) else range(1)
        slices = []
        for k in frames:
            at = env_at(k) if env_at is not None else env
            slices.append(effect.coords(layer, at, at.vertices, times[k]))
        if len(slices) == 1:  # a view, not a copy, of the one slice
            coords = slices[0][0][None].astype(dtype, copy=False)
            valid = slices[0][1][None]
        else:
            coords = np.stack([c for c, _ in slices]).astype(dtype, copy=False)
            valid = np.stack([v for _, v in slices])
        out.append(
            LayerCoords(i, effect.name, effect.components, coords, valid, effect.export_parts)
        )
    return out
