"""The model matrix and the camera (DESIGN §2, §4)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Discriminator, Field, Tag, model_validator

from schemas.base import (
    Depth,
    Extent,
    FovDeg,
    Mat4,
    Strict,
    Vec3,
    affine4,
    check_pose,
    fail,
)


class TRS(Strict):
    """Model matrix ``T · Rz · Ry · Rx · S`` (angles in degrees, X applied first)."""

    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate_deg: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)


ModelMatrix = Annotated[Mat4, Field(description="4×4, rows, translation in the last column")]


class LookAtCamera(Strict):
    eye: Vec3 = (0.0, 0.0, 3.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_y_deg: FovDeg = 45.0
    near: Depth = 0.1
    far: Depth = 100.0
    aspect: Extent | None = Field(None, description="default: output width / height")

    @model_validator(mode="after")
    def _frame(self) -> LookAtCamera:
        check_pose(self.eye, self.target, self.up)
        if not self.far > self.near:
            raise fail("must be greater than near", "far")
        return self


def _camera_kind(value: Any) -> str:
    if isinstance(value, MatrixCamera) or (
        isinstance(value, dict) and ("view" in value or "projection" in value)
    ):
        return "~matrices"
    return "~look_at"


class MatrixCamera(Strict):
    view: Mat4
    projection: Mat4

    @model_validator(mode="after")
    def _invertible(self) -> MatrixCamera:
        affine4(self.view, "view")
        return self


Camera = Annotated[
    Annotated[LookAtCamera, Tag("~look_at")] | Annotated[MatrixCamera, Tag("~matrices")],
    Discriminator(_camera_kind),
]
