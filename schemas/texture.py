"""Textures a scene names: builtin, inline image data, an uploaded asset, or a sphere map made
from a panorama (DESIGN §4)."""

from __future__ import annotations

import base64
from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag

from schemas.base import AssetId, AtMost, Base64Text, Strict, by_keys


class BuiltinTexture(Strict):
    """``checker`` (8×8 squares), ``uv-grid`` (coloured grid, asymmetric, labelled corners),
    ``spot`` (a soft-edged white disc on transparent black, for projectors)."""

    builtin: Literal["checker", "uv-grid", "spot"]
    size: Annotated[int, Field(ge=1), AtMost("texture_side")] = 256
    linear: bool = False


class DataTexture(Strict):
    """A PNG, JPEG or EXR file (base64). 8-bit data is sRGB unless ``linear``."""

    data: Annotated[str, Base64Text()]
    linear: bool = False

    def payload(self) -> bytes:
        return base64.b64decode(self.data)


class AssetTexture(Strict):
    """An image file (PNG, JPEG or EXR) uploaded once as an asset. 8-bit data is sRGB unless
    ``linear``."""

    asset: AssetId
    linear: bool = False


SourceTexture = Annotated[
    Annotated[BuiltinTexture, Tag("~builtin")]
    | Annotated[DataTexture, Tag("~data")]
    | Annotated[AssetTexture, Tag("~asset")],
    Discriminator(
        by_keys({"builtin": "~builtin", "data": "~data", "asset": "~asset"}, "source_texture_kind"),
        custom_error_type="texture_kind",
        custom_error_message="must have 'builtin', 'data' or 'asset'",
    ),
]


class SphereMapFrom(Strict):
    """A sphere map generated from an equirectangular panorama (Blythe's construction)."""

    sphere_map_from: SourceTexture
    size: Annotated[int, Field(ge=2), AtMost("texture_side")] = 512


Texture = Annotated[
    Annotated[BuiltinTexture, Tag("~builtin")]
    | Annotated[DataTexture, Tag("~data")]
    | Annotated[AssetTexture, Tag("~asset")]
    | Annotated[SphereMapFrom, Tag("~sphere_map_from")],
    Discriminator(
        by_keys(
            {
                "builtin": "~builtin",
                "data": "~data",
                "asset": "~asset",
                "sphere_map_from": "~sphere_map_from",
            },
            "texture_kind",
        ),
        custom_error_type="texture_kind",
        custom_error_message="must have one of 'builtin', 'data', 'asset' or 'sphere_map_from'",
    ),
]
