"""The projector layer (DESIGN §3, projector)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from schemas.base import Depth, Extent, FovDeg, Vec3, check_pose, fail
from schemas.layers.base import LayerBase


class ProjectorLayer(LayerBase):
    """Projective texturing: ``(s, t, r, q) = B · P · L · M · (x, y, z, 1)``."""

    effect: Literal["projector"]
    address: Literal["border", "edge"] = "border"
    eye: Vec3
    target: Vec3
    up: Vec3 = (0.0, 1.0, 0.0)
    projection: Literal["perspective", "orthographic"] = "perspective"
    fov_y_deg: FovDeg = 30.0
    height: Extent = Field(2.0, description="orthographic: the extent along up")
    aspect: Extent | None = Field(None, description="default: the texture's width / height")
    near: Depth = 0.1
    far: Depth = 100.0
    backface: Literal["normal", "lighting", "none"] = "normal"
    depth_clip: bool = False

    @model_validator(mode="after")
    def _frame(self) -> ProjectorLayer:
        check_pose(self.eye, self.target, self.up)
        if not self.far > self.near:
            raise fail("must be greater than near", "far")
        return self

    def reads(self) -> frozenset[str]:
        return frozenset() if self.backface == "none" else frozenset({"normal"})
