"""The projector layer (DESIGN §3, projector)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from schemas.base import Depth, Extent, FovDeg, Strict, Vec3, check_pose, fail
from schemas.layers.base import LayerBase


class DepthOcclusion(Strict):
    """A depth pass from the projector (DESIGN §13): its own frustum rendered into a
    ``resolution``² depth map; a fragment is lit where its depth from the projector, less
    ``bias`` + ``slope_bias`` × the depth map's slope there, is not behind the map's."""

    mode: Literal["depth"]
    resolution: int = Field(2048, ge=16, le=8192)
    bias: float = Field(
        0.0001,
        ge=0,
        le=1,
        allow_inf_nan=False,
        description="constant depth bias, in depth units (the lookup compares z − bias);"
        " docs/accuracy-cost.md measures its acne and leaks",
    )
    slope_bias: float = Field(2.0, ge=0, le=1e3, allow_inf_nan=False)
    filter: Literal["nearest", "pcf3", "pcf5"] = "pcf3"


class Falloff(Strict):
    """``linear``: 1 − d/range (0 beyond); ``inverse_square``: (range/d)², 1 within range.
    d: the distance from the projector's eye (orthographic: along its forward axis)."""

    mode: Literal["inverse_square", "linear"]
    range: Depth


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
    occlusion: Literal["none"] | DepthOcclusion = "none"
    falloff: Literal["none"] | Falloff = "none"
    edge_softness: float = Field(
        0.0, ge=0, le=0.5, allow_inf_nan=False, description="fraction of the half-width"
    )

    @model_validator(mode="after")
    def _frame(self) -> ProjectorLayer:
        check_pose(self.eye, self.target, self.up)
        if not self.far > self.near:
            raise fail("must be greater than near", "far")
        return self

    def reads(self) -> frozenset[str]:
        return frozenset() if self.backface == "none" else frozenset({"normal"})
