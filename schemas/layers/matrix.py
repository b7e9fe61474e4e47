"""The texture-matrix layer (DESIGN §3, matrix)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, FiniteFloat, model_validator

from schemas.base import Mat3, Vec2, fail
from schemas.layers.base import Address, LayerBase

MatrixSource = Literal["uv", "position_object", "position_eye", "normal_object", "normal_eye"]


class MatrixLayer(LayerBase):
    """Texture-matrix animation: ``[s', t', 1] = A(t) · [s, t, 1]``. The source (s, t) is the
    mesh UV, or the x, y of the position or normal in object or eye space."""

    effect: Literal["matrix"]
    address: Address = "repeat"
    source: MatrixSource = "uv"
    matrix: Mat3 | None = Field(None, description="3×3 affine (last row 0, 0, 1)")
    offset: Vec2 = (0.0, 0.0)
    rotate_deg: FiniteFloat = 0.0
    scale: Vec2 = (1.0, 1.0)
    center: Vec2 = (0.5, 0.5)
    scroll_per_s: Vec2 = (0.0, 0.0)
    rotate_deg_per_s: FiniteFloat = 0.0

    @model_validator(mode="after")
    def _matrix(self) -> MatrixLayer:
        if self.matrix is not None:
            if tuple(self.matrix[2]) != (0.0, 0.0, 1.0):
                raise fail("must be affine: its last row must be [0, 0, 1]", "matrix", "2")
            # By value, not by presence: the canonical form (``canonical``) writes every field,
            # so a check on which fields were given would reject the service's own copy.
            # (``center`` stays allowed: it is the pivot of ``rotate_deg_per_s``)
            for name in ("offset", "rotate_deg", "scale"):
                if getattr(self, name) != type(self).model_fields[name].default:
                    raise fail(
                        "cannot be given together with 'matrix' (leave it at its default)", name
                    )
        return self

    def animated(self) -> bool:
        return self.scroll_per_s != (0.0, 0.0) or self.rotate_deg_per_s != 0.0

    def reads(self) -> frozenset[str]:
        return frozenset({"uv" if self.source == "uv" else self.source.split("_")[0]})
