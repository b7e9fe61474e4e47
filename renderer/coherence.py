"""Whether a job's frames share one view (DESIGN §21): then which triangle covers each sample
is the same in every frame, and ``renderer.gl.coherence`` rasterises it once and re-shades
each frame. No GL here."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from renderer.effects.registry import effect_of
from renderer.env import Env
from schemas.layers import LayerBase
from schemas.quality import QualityKnobs


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and bool(np.array_equal(a, b))


def static_view(
    layers: Sequence[LayerBase], env_at: Callable[[int], Env], times: Sequence[float]
) -> bool:
    """Whether frame k (at ``times[k]``, with ``env_at(k)``'s matrices) sees the same mesh
    through the same model, camera and projection, and every layer with a pose (a projector)
    holds it, at every k. The viewport is the job's, one for all frames."""
    if not times:
        return True
    first = env_at(0)
    poses = [effect_of(layer).pose(layer, first, times[0]) for layer in layers]
    for k in range(1, len(times)):
        env = env_at(k)
        if env.mesh is not first.mesh:
            return False
        for a, b in ((env.model, first.model), (env.view, first.view), (env.proj, first.proj)):
            if not _same(a, b):
                return False
        if not _same(env.model_c, first.model_c):
            return False
        for layer, pose in zip(layers, poses, strict=True):
            if not _same(effect_of(layer).pose(layer, env, times[k]), pose):
                return False
    return True


def frame_coherent(
    knobs: QualityKnobs,
    layers: Sequence[LayerBase],
    env_at: Callable[[int], Env],
    times: Sequence[float],
) -> bool:
    """``frame_coherence: auto`` and a static view with more than one distinct frame time
    (``times``: the frames the job renders)."""
    if knobs.frame_coherence == "off" or len(set(times)) < 2:
        return False
    return static_view(layers, env_at, times)
