"""What every layer has: a texture, its sampler, and how it combines (DESIGN §3)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

from schemas.base import Color, Strict
from schemas.names import TextureName

Address = Literal["repeat", "mirror", "edge", "border"]
Filter = Literal["nearest", "linear", "trilinear"]
Combine = Literal["modulate", "add", "replace", "mix"]


class LayerBase(Strict):
    """Each effect's model (``schemas/layers/<effect>.py``) adds ``effect`` (a one-value
    ``Literal``: the effect's name), its ``address`` default and its own fields."""

    if TYPE_CHECKING:  # declared by every subclass
        effect: str
        address: Address

    texture: TextureName = Field(description="a name in `textures`")
    filter: Filter = "trilinear"
    anisotropy: int = Field(1, ge=1, le=16)
    border_color: Color = (0.0, 0.0, 0.0, 0.0)
    combine: Combine = "modulate"
    strength: float = Field(1.0, ge=0, le=16, allow_inf_nan=False)

    def animated(self) -> bool:
        """Whether the layer's coordinates change with time."""
        return False

    def samples_cube(self) -> bool:
        """Whether the layer's texture must be a cube map (else a 2D image)."""
        return False

    def reads(self) -> frozenset[str]:
        """The mesh attributes the layer reads besides positions (``normal``, ``uv``)."""
        return frozenset()
