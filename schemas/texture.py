"""Textures a scene names: builtin, inline image data, an uploaded asset, a sphere map made
from a panorama (DESIGN §4); a cube map from six of them, or another texture converted between
environment layouts (DESIGN §12)."""

from __future__ import annotations

import base64
from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag

from schemas.base import AssetId, AtMost, Base64Text, Strict, by_keys
from schemas.names import TextureName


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


Layout = Literal["equirect", "cube", "dual_paraboloid", "sphere"]
FACES = ("px", "nx", "py", "ny", "pz", "nz")  # GL's face order: +X, −X, +Y, −Y, +Z, −Z


class Faces(Strict):
    """The six faces of a cube map, each the name of a square image texture in ``textures``
    (equal sizes). A face image's top row is its first row in GL (t = 0), as cube-map tools
    write them."""

    px: TextureName
    nx: TextureName
    py: TextureName
    ny: TextureName
    pz: TextureName
    nz: TextureName

    def names(self) -> tuple[str, ...]:
        return tuple(getattr(self, f) for f in FACES)


class CubeFaces(Strict):
    """A cube map (DESIGN §12) from six image textures."""

    cube_faces: Faces


class Convert(Strict):
    """Another texture of the scene resampled from one environment layout to another in
    float64 (area-averaged where it shrinks; DESIGN §12). ``size``: the cube's face side, the
    sphere map's side, or the height of an equirect or dual-paraboloid map (2·size wide)."""

    convert: TextureName = Field(description="a name in `textures`: an image, or a cube map")
    from_: Layout = Field(alias="from")
    to: Layout
    size: Annotated[int, Field(ge=2), AtMost("texture_side")] = 512

    def shape(self) -> tuple[int, int, int]:
        """(faces, height, width) of the result."""
        return layout_shape(self.to, self.size)


def layout_shape(layout: str, size: int) -> tuple[int, int, int]:
    """(faces, height, width) of a map of ``layout`` and ``size``: the cube's face side, the
    sphere map's side, or the height of a 2:1 equirect or dual-paraboloid map."""
    if layout == "cube":
        return (6, size, size)
    if layout == "sphere":
        return (1, size, size)
    return (1, size, 2 * size)


def is_cube(spec: object) -> bool:
    """Whether a texture spec makes a cube map (six faces) rather than a 2D image."""
    return isinstance(spec, CubeFaces) or (isinstance(spec, Convert) and spec.to == "cube")


Texture = Annotated[
    Annotated[BuiltinTexture, Tag("~builtin")]
    | Annotated[DataTexture, Tag("~data")]
    | Annotated[AssetTexture, Tag("~asset")]
    | Annotated[SphereMapFrom, Tag("~sphere_map_from")]
    | Annotated[CubeFaces, Tag("~cube_faces")]
    | Annotated[Convert, Tag("~convert")],
    Discriminator(
        by_keys(
            {
                "builtin": "~builtin",
                "data": "~data",
                "asset": "~asset",
                "sphere_map_from": "~sphere_map_from",
                "cube_faces": "~cube_faces",
                "convert": "~convert",
            },
            "texture_kind",
        ),
        custom_error_type="texture_kind",
        custom_error_message="must have one of 'builtin', 'data', 'asset', 'sphere_map_from',"
        " 'cube_faces' or 'convert'",
    ),
]
