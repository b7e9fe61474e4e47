"""The sphere-map layer (DESIGN §3, sphere_map)."""

from __future__ import annotations

from typing import Literal

from schemas.layers.base import Address, LayerBase


class SphereMapLayer(LayerBase):
    """Reflection mapping from eye-space normals (``normal``) or OpenGL's GL_SPHERE_MAP
    (``reflection``)."""

    effect: Literal["sphere_map"]
    address: Address = "edge"
    mode: Literal["normal", "reflection"] = "reflection"

    def reads(self) -> frozenset[str]:
        return frozenset({"normal"})
