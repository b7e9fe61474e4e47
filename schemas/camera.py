"""The model matrix and the camera (DESIGN §2, §4)."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import Discriminator, Field, FiniteFloat, Tag, model_validator
from pydantic_core import PydanticCustomError

from schemas.base import (
    AtMost,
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


class Orbit(Strict):
    """A turntable (DESIGN §16): frame k puts the eye at azimuth ``start_deg`` + 360° · k /
    ``frames`` around the target's vertical (+Y) axis, at ``elevation_deg`` above the target's
    horizontal plane and ``distance`` from it; each defaults to the ``eye``'s own."""

    frames: Annotated[
        int,
        Field(ge=1, description="frames in one turn (the job renders this many)"),
        AtMost("frames"),
    ]
    elevation_deg: Annotated[float, Field(gt=-90, lt=90, allow_inf_nan=False)] | None = None
    distance: Depth | None = None
    start_deg: FiniteFloat | None = Field(None, description="default: the eye's azimuth")

    def eye(self, k: int, eye: Vec3, target: Vec3) -> Vec3:
        """The eye of frame ``k`` (in Python floats, the offset taken in units of the largest
        coordinate so that no finite input overflows on the way; the result can be inf,
        which validation refuses)."""
        s = max(1.0, *map(abs, eye), *map(abs, target))
        v = [e / s - t / s for e, t in zip(eye, target, strict=True)]
        r = self.distance if self.distance is not None else math.hypot(*v) * s
        if self.elevation_deg is not None:
            el = math.radians(self.elevation_deg)
        else:
            el = math.atan2(v[1], math.hypot(v[0], v[2]))
        az0 = math.radians(self.start_deg) if self.start_deg is not None else math.atan2(v[0], v[2])
        az = az0 + 2 * math.pi * (k / self.frames)
        x = r * math.cos(el) * math.sin(az)
        y = r * math.sin(el)
        z = r * math.cos(el) * math.cos(az)
        return (target[0] + x, target[1] + y, target[2] + z)


class LookAtCamera(Strict):
    eye: Vec3 = (0.0, 0.0, 3.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_y_deg: FovDeg = 45.0
    near: Depth = 0.1
    far: Depth = 100.0
    aspect: Extent | None = Field(None, description="default: output width / height")
    orbit: Orbit | None = Field(None, description="a turntable around the target")

    @model_validator(mode="after")
    def _frame(self) -> LookAtCamera:
        check_pose(self.eye, self.target, self.up)
        if not self.far > self.near:
            raise fail("must be greater than near", "far")
        if self.orbit is not None:
            for k in range(self.orbit.frames):
                eye = self.eye_at(k)
                if not all(math.isfinite(c) for c in eye):
                    raise fail(f"frame {k}: the eye would be beyond float range", "orbit")
                try:
                    check_pose(eye, self.target, self.up)
                except PydanticCustomError as exc:
                    raise fail(f"frame {k}: {exc.message()}", "orbit") from None
        return self

    def eye_at(self, k: int) -> Vec3:
        """The eye of frame ``k``: ``eye``, or the orbit's."""
        return self.eye if self.orbit is None else self.orbit.eye(k, self.eye, self.target)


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
