"""The environment-map layer (DESIGN §12, environment)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, FiniteFloat

from schemas.layers.base import LayerBase


class EnvironmentLayer(LayerBase):
    """View-independent environment mapping in world space: the reflected view vector (or the
    normal) looked up in an equirectangular, cube or dual-paraboloid map."""

    effect: Literal["environment"]
    address: Literal["edge"] = Field(
        "edge", description="each mapping addresses its texture itself (the equirect wraps in s)"
    )
    mapping: Literal["equirect", "cube", "dual_paraboloid"] = "equirect"
    vector: Literal["reflection", "normal"] = "reflection"
    rotate_y_deg: FiniteFloat = Field(
        0.0, description="turns the environment counter-clockwise seen from +Y"
    )

    def samples_cube(self) -> bool:
        return self.mapping == "cube"

    def reads(self) -> frozenset[str]:
        return frozenset({"normal"})
