"""The effects, by name. To add one: write ``renderer/effects/<name>.py`` (an ``EFFECT``) and
its GLSL, and list the module here; its schema goes in ``schemas/layers/``. Every schema layer
model must have its effect and every effect its model: checked on import."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from renderer.effects import environment, matrix, projector, sphere_map
from renderer.effects.base import Effect
from schemas.layers import LAYER_MODELS, LayerBase

EFFECTS: dict[str, Effect[Any, Any]] = {
    module.EFFECT.name: module.EFFECT for module in (matrix, projector, sphere_map, environment)
}

_models = {effect.schema for effect in EFFECTS.values()}
if _models != set(LAYER_MODELS):
    raise ImportError(
        "layer models without an effect, or effects without a model: "
        f"{sorted(m.__name__ for m in _models ^ set(LAYER_MODELS))}"
    )


def effect_of(layer: LayerBase) -> Effect[Any, Any]:
    return EFFECTS[layer.effect]


def attributes_read(layers: Iterable[LayerBase]) -> frozenset[str]:
    """Mesh attributes any layer reads (positions are always read)."""
    out = {"position"}
    for layer in layers:
        out |= effect_of(layer).reads(layer)
    return frozenset(out)
