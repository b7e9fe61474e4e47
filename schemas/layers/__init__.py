"""The layer union: one model per effect, each in its own module. To add an effect, add its
model to ``AnyLayer``; the discriminator, its error message and ``EFFECT_NAMES`` follow."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Union, get_args

from pydantic import Discriminator, Tag

from schemas.layers.base import Address, Combine, Filter, LayerBase
from schemas.layers.environment import EnvironmentLayer
from schemas.layers.matrix import MatrixLayer
from schemas.layers.projector import ProjectorLayer
from schemas.layers.sphere_map import SphereMapLayer

AnyLayer = MatrixLayer | ProjectorLayer | SphereMapLayer | EnvironmentLayer
LAYER_MODELS: tuple[type[LayerBase], ...] = get_args(AnyLayer)


def effect_name(model: type[LayerBase]) -> str:
    """The effect a layer model is for: the one value of its ``effect`` Literal."""
    (name,) = get_args(model.model_fields["effect"].annotation)
    return str(name)


EFFECT_NAMES: tuple[str, ...] = tuple(effect_name(m) for m in LAYER_MODELS)


def _effect(value: Any) -> str | None:
    effect = value.get("effect") if isinstance(value, dict) else getattr(value, "effect", None)
    return f"~{effect}" if effect in EFFECT_NAMES else None


if TYPE_CHECKING:
    Layer = AnyLayer
else:
    Layer = Annotated[
        Union[tuple(Annotated[m, Tag(f"~{effect_name(m)}")] for m in LAYER_MODELS)],  # noqa: UP007
        Discriminator(
            _effect,
            custom_error_type="effect",
            custom_error_message="must be one of " + ", ".join(f"'{n}'" for n in EFFECT_NAMES),
            custom_error_context={"field": "effect"},
        ),
    ]

__all__ = [
    "EFFECT_NAMES",
    "LAYER_MODELS",
    "Address",
    "AnyLayer",
    "Combine",
    "EnvironmentLayer",
    "Filter",
    "Layer",
    "LayerBase",
    "MatrixLayer",
    "ProjectorLayer",
    "SphereMapLayer",
    "effect_name",
]
