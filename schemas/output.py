"""What a job writes: frame size and formats, the coordinate export, the report (DESIGN §4)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag, model_validator

from schemas.base import AtMost, Color, IntegerOnly, IntegerSchema, Positive, Strict, fail

MASK_LAYERS = 24
"""Layers mask.png can hold: one bit each in its red, green and blue bytes."""


class ReportOptions(Strict):
    """What report.json holds beyond timings, work and QA. ``accuracy``: each rendered frame's
    error against the reference renderer (up to 8 frames, evenly spread; on a pixel subgrid
    when the frame is large: at most 2²⁰ reference samples a frame, 65536 pixels at the
    default 4 × 4 samples), and the time that took."""

    accuracy: bool = False
    accuracy_samples: int = Field(4, ge=1, le=8, description="reference samples per pixel side")
    mask: bool = Field(
        False,
        description="write mask.png, the validity of each layer at each pixel of frame 0"
        " (single-sample): bit i of the red, green, blue bytes (layers 0-7, 8-15, 16-23) is set"
        " where layer i is valid; alpha is 255 where the mesh covers the pixel, 0 elsewhere",
    )


Side = Annotated[int, Field(ge=1), AtMost("output_side"), IntegerOnly]


class Bake(Strict):
    """One layer rendered into the mesh's UV space (DESIGN §14): ``bake_layer{i}.png|exr``,
    the layer's colour × strength at the surface point each texel maps to (frame 0; a
    view-dependent layer from frame 0's camera), alpha 0 where the layer does not apply,
    filled ``padding`` texels into the gutters from the nearest texel a triangle covers."""

    layer: Annotated[int, Field(ge=0, description="the index of the layer baked"), IntegerOnly]
    size: Annotated[
        Annotated[Side, Tag("~side")] | Annotated[tuple[Side, Side], Tag("~pair")],
        Discriminator(lambda v: "~pair" if isinstance(v, list | tuple) else "~side"),
    ] = Field(1024, description="the bake's side, or [width, height], in texels")
    padding: Annotated[int, Field(ge=0, le=64), IntegerOnly] = Field(
        8, description="texels the baked colour is dilated into the gutters around each chart"
    )
    format: Literal["png", "exr"] = "png"

    @property
    def shape(self) -> tuple[int, int]:
        """(width, height)."""
        return (self.size, self.size) if isinstance(self.size, int) else self.size

    def file_name(self) -> str:
        return bake_name(self.layer, self.format)


def bake_name(layer: int, fmt: str) -> str:
    return f"bake_layer{layer}.{fmt}"


class Output(Strict):
    width: Annotated[int, Field(ge=1), AtMost("output_side")] = 256
    height: Annotated[int, Field(ge=1), AtMost("output_side")] = 256
    formats: list[Literal["png", "exr", "webp", "gif", "glb", "usdz", "usda"]] = Field(
        default_factory=lambda: ["png"],  # type: ignore[arg-type]
        description="png, exr: a file per frame; webp (lossless), gif (256 colours): every"
        " frame in one animated file, frames.webp / frames.gif, at ``fps``; glb: scene.glb,"
        " the mesh with its layers as glTF carries them, the camera and the projectors"
        " (DESIGN §15); usdz: scene.usdz, the same as USD carries it (UsdTransform2d, primvars,"
        " cameras, a DomeLight; DESIGN §26); usda: scene.usda, as text, its textures in"
        " textures/ beside it (for reading: a job keeps no folder, use usdz there)",
    )
    fps: Positive | None = Field(
        None, description="an animation's frame rate; default: frames.fps, else 24"
    )
    png_bits: Annotated[Literal[8, 16], IntegerOnly, IntegerSchema] = 8
    exr_type: Literal["half", "float"] = "half"
    background: Color = (0.0, 0.0, 0.0, 0.0)
    texcoords: Literal["npz", "json", "none"] = "npz"
    npz_compression: bool = Field(
        False,
        description="zlib-compress texcoords.npz: about half the bytes, several times the"
        " time (bench/export.py); off by default",
    )

    bake: list[Bake] = Field(
        default_factory=list,
        description="layers baked into the mesh's UV space (DESIGN §14); the mesh needs uvs,"
        " or mesh.uvs 'generate'",
    )

    @model_validator(mode="after")
    def _formats(self) -> Output:
        if len(set(self.formats)) != len(self.formats):
            raise fail("must not repeat a format", "formats")
        seen: set[int] = set()
        for k, bake in enumerate(self.bake):
            if bake.layer in seen:
                raise fail(f"layer {bake.layer} is baked twice", f"bake/{k}/layer")
            seen.add(bake.layer)
        return self


ANIMATIONS = ("webp", "gif")
"""Formats that hold every frame in one file (``frames.<format>``)."""

FRAME_FORMATS = ("png", "exr")
"""Formats that write a file per frame (``frames/<n>.<format>``)."""

GLB = "glb"
"""The format of scene.glb: not pixels but the scene (``renderer/export/glb/``)."""

USDZ = "usdz"
"""The format of scene.usdz, the one a job serves (``GET /v1/jobs/{id}/scene.usdz``)."""

USD_FORMATS = (USDZ, "usda")
"""The formats of scene.usdz / scene.usda: the scene as USD (``renderer/export/usd/``)."""

SCENE_FORMATS = (GLB, *USD_FORMATS)
"""Formats that hold the scene, not pixels: a job asking only for these draws no frame."""


def frame_bytes_per_pixel(output: Output, fmt: str) -> int:
    """Uncompressed bytes per pixel of one RGBA frame (or bake texel) in ``fmt`` (0: not a
    frame format)."""
    if fmt in SCENE_FORMATS:
        return 0
    if fmt in ANIMATIONS:
        return 4
    if fmt == "png":
        return 4 * output.png_bits // 8
    return 4 * (2 if output.exr_type == "half" else 4)
