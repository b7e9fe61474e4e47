"""The scene: what a render request says (DESIGN §4). Conventions are those of DESIGN §2.

Unions are told apart by a callable discriminator whose tags start with ``~``, so validation
errors point at request fields only (``schemas.errors`` drops the tags).
"""

from __future__ import annotations

import base64
import binascii
from collections.abc import Callable
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    FiniteFloat,
    Tag,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from schemas.arrays import Rows2, Rows3, Triangles
from schemas.errors import escape
from schemas.limits import DEFAULT_LIMITS, Limits

Vec2 = tuple[FiniteFloat, FiniteFloat]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Vec4 = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
Mat3 = tuple[Vec3, Vec3, Vec3]
Mat4 = tuple[Vec4, Vec4, Vec4, Vec4]
Color = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
# Frustum ranges: wide, but inside what tests/stability proves finite (a 5e-324° field of
# view or a 1e-320 aspect would overflow the projection matrix); stated in the schema.
FovDeg = Annotated[float, Field(ge=1e-6, lt=180, allow_inf_nan=False)]
Depth = Annotated[float, Field(gt=0, le=1e150, allow_inf_nan=False)]  # 2·far·near finite
Extent = Annotated[float, Field(ge=1e-6, le=1e6, allow_inf_nan=False)]


def _integer(value: Any) -> Any:
    """An integer choice takes integers only: a Literal alone would take ``true`` for 1 and
    ``4.0`` for 4 (they compare equal)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise PydanticCustomError("int_type", "Input should be a valid integer")
    return value


IntegerOnly = BeforeValidator(_integer)
IntegerSchema = Field(json_schema_extra={"type": "integer"})
"""Annotations of an integer ``Literal``: integers only, and the schema says so."""

MESH_FORMATS = ("obj", "glb", "gltf", "ply", "stl", "off")


def limits_of(info: ValidationInfo) -> Limits:
    ctx = info.context or {}
    limits = ctx.get("limits") if isinstance(ctx, dict) else None
    return limits if isinstance(limits, Limits) else DEFAULT_LIMITS


def fail(message: str, field: str | None = None, at: str = "") -> PydanticCustomError:
    """A value error, optionally naming the sub-field (appended to the pointer)."""
    ctx: dict[str, Any] = {"at": at}
    if field is not None:
        ctx["field"] = field
    return PydanticCustomError("scene", message, ctx)


class Strict(BaseModel):
    """Every model: unknown fields rejected, immutable, and strict types (no coercion: ``"4"``
    is not an integer, ``0`` and ``"yes"`` are not booleans), so the JSON Schema says exactly
    what is accepted. Scenes are validated from JSON text (``parse_scene_json``), where strict
    mode still takes an array for a tuple and an integer for a number."""

    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        arbitrary_types_allowed=True,
        strict=True,
        # a default is checked like a given value: under a limit below it (a subdivision
        # or output size) the omitted field is refused, as the canonical form, which
        # writes it, would be
        validate_default=True,
    )


def by_keys(options: dict[str, str], name: str) -> Callable[[Any], str | None]:
    """A discriminator choosing a union member by which key a JSON object holds."""

    def choose(value: Any) -> str | None:
        if isinstance(value, BaseModel):
            value = value.__dict__
        if not isinstance(value, dict):
            return None
        for key, tag in options.items():
            if key in value:
                return tag
        return None

    choose.__name__ = name
    return choose


def _decode_base64(value: str, limit: int) -> bytes:
    if len(value) * 3 // 4 > limit:
        raise fail(f"decoded data would exceed the {limit}-byte limit")
    try:
        return base64.b64decode(value, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise fail(f"is not valid base64: {exc}") from None


# --------------------------------------------------------------------------- meshes


class BuiltinMesh(Strict):
    """A generated mesh with normals and UVs. ``subdivisions`` = s gives a sphere or torus of
    8s × 4s quads, a plane of s × s quads and a cube of s × s quads per face."""

    builtin: Literal["sphere", "torus", "plane", "cube"]
    subdivisions: int = Field(4, ge=1)

    @field_validator("subdivisions")
    @classmethod
    def _within_limit(cls, v: int, info: ValidationInfo) -> int:
        top = limits_of(info).builtin_subdivisions
        if v > top:
            raise fail(f"must be at most {top}")
        return v

    def counts(self) -> tuple[int, int]:
        """(vertices, triangles) this mesh will have."""
        s = self.subdivisions
        if self.builtin in ("sphere", "torus"):
            return (8 * s + 1) * (4 * s + 1), 2 * 8 * s * 4 * s
        if self.builtin == "plane":
            return (s + 1) ** 2, 2 * s * s
        return 6 * (s + 1) ** 2, 6 * 2 * s * s


class InlineMesh(Strict):
    """Arrays given in the request. Without ``indices`` every 3 positions form a triangle."""

    positions: Rows3
    normals: Rows3 | None = None
    uvs: Rows2 | None = None
    indices: Triangles | None = None

    @model_validator(mode="after")
    def _consistent(self, info: ValidationInfo) -> InlineMesh:
        limits = limits_of(info)
        n = len(self.positions)
        if n == 0:
            raise fail("must hold at least one vertex", "positions")
        if n > limits.vertices:
            raise fail(f"{n} vertices exceed the limit of {limits.vertices}", "positions")
        for name in ("normals", "uvs"):
            arr = getattr(self, name)
            if arr is not None and len(arr) != n:
                raise fail(f"has {len(arr)} rows but positions has {n}", name)
        if self.indices is None:
            if n % 3:
                raise fail("without indices the vertex count must be a multiple of 3", "positions")
            tris = n // 3
        else:
            tris = len(self.indices)
            if tris == 0:
                raise fail("must hold at least one triangle", "indices")
            bad = np.argwhere((self.indices < 0) | (self.indices >= n))
            if len(bad):
                i, j = bad[0]
                raise fail(
                    f"index {self.indices[i, j]} is out of range [0, {n})", "indices", f"{i}/{j}"
                )
        if tris > limits.triangles:
            raise fail(f"{tris} triangles exceed the limit of {limits.triangles}", "indices")
        return self


MeshFormat = Literal["obj", "glb", "gltf", "ply", "stl", "off"]


class FileMesh(Strict):
    """A mesh file (base64), loaded with trimesh without merging or reordering vertices."""

    data: str = Field(description="base64 of the file's bytes")
    format: MeshFormat

    @field_validator("data")
    @classmethod
    def _base64(cls, v: str, info: ValidationInfo) -> str:
        _decode_base64(v, limits_of(info).body_bytes)
        return v

    def payload(self) -> bytes:
        return base64.b64decode(self.data)


AssetId = Annotated[
    str,
    Field(
        pattern=r"^[0-9a-f]{64}$",
        description="the sha256 (hex) of an asset uploaded with POST /v1/assets",
    ),
]


class AssetMesh(Strict):
    """A mesh file uploaded once as an asset. ``format`` defaults to the one the asset was
    uploaded with."""

    asset: AssetId
    format: MeshFormat | None = None


Mesh = Annotated[
    Annotated[BuiltinMesh, Tag("~builtin")]
    | Annotated[FileMesh, Tag("~file")]
    | Annotated[InlineMesh, Tag("~inline")]
    | Annotated[AssetMesh, Tag("~asset")],
    Discriminator(
        by_keys(
            {"builtin": "~builtin", "data": "~file", "positions": "~inline", "asset": "~asset"},
            "mesh_kind",
        ),
        custom_error_type="mesh_kind",
        custom_error_message="must have one of 'builtin', 'positions', 'data' or 'asset'",
    ),
]

# --------------------------------------------------------------------------- model, camera


class TRS(Strict):
    """Model matrix ``T · Rz · Ry · Rx · S`` (angles in degrees, X applied first)."""

    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate_deg: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)


def _affine4(m: Mat4, what: str) -> Mat4:
    if tuple(m[3]) != (0.0, 0.0, 0.0, 1.0):
        raise fail(f"{what} must be affine: its last row must be [0, 0, 0, 1]", at="3")
    return m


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
        _affine4(self.view, "view")
        return self


Camera = Annotated[
    Annotated[LookAtCamera, Tag("~look_at")] | Annotated[MatrixCamera, Tag("~matrices")],
    Discriminator(_camera_kind),
]


def check_pose(eye: Vec3, target: Vec3, up: Vec3) -> None:
    """A look-at frame must exist: eye ≠ target, up not parallel to the view direction."""
    # in units of the largest coordinate, so no finite input overflows (1e308 − (−1e308))
    e, t = np.asarray(eye, dtype=np.float64), np.asarray(target, dtype=np.float64)
    scale = max(1.0, float(np.abs(e).max()), float(np.abs(t).max()))
    f = t / scale - e / scale
    nf = float(np.linalg.norm(f))
    if not nf > 1e-12 * max(1.0, float(np.abs(e).max())) / scale:
        raise fail("must differ from eye", "target")
    u = np.asarray(up, dtype=np.float64)
    top = float(np.abs(u).max())
    if not top > 0:
        raise fail("must not be the zero vector", "up")
    u = u / top
    nu = float(np.linalg.norm(u))
    if float(np.linalg.norm(np.cross(f / nf, u / nu))) < 1e-9:
        raise fail("must not be parallel to the view direction (target − eye)", "up")


# --------------------------------------------------------------------------- textures


class BuiltinTexture(Strict):
    """``checker`` (8×8 squares), ``uv-grid`` (coloured grid, asymmetric, labelled corners),
    ``spot`` (a soft-edged white disc on transparent black, for projectors)."""

    builtin: Literal["checker", "uv-grid", "spot"]
    size: int = Field(256, ge=1)
    linear: bool = False

    @field_validator("size")
    @classmethod
    def _within(cls, v: int, info: ValidationInfo) -> int:
        top = limits_of(info).texture_side
        if v > top:
            raise fail(f"must be at most {top}")
        return v


class DataTexture(Strict):
    """A PNG, JPEG or EXR file (base64). 8-bit data is sRGB unless ``linear``."""

    data: str
    linear: bool = False

    @field_validator("data")
    @classmethod
    def _base64(cls, v: str, info: ValidationInfo) -> str:
        _decode_base64(v, limits_of(info).body_bytes)
        return v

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
    size: int = Field(512, ge=2)

    @field_validator("size")
    @classmethod
    def _within(cls, v: int, info: ValidationInfo) -> int:
        top = limits_of(info).texture_side
        if v > top:
            raise fail(f"must be at most {top}")
        return v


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

# --------------------------------------------------------------------------- layers

Address = Literal["repeat", "mirror", "edge", "border"]
Filter = Literal["nearest", "linear", "trilinear"]
Combine = Literal["modulate", "add", "replace", "mix"]


class LayerBase(Strict):
    texture: str = Field(description="a name in `textures`")
    filter: Filter = "trilinear"
    anisotropy: int = Field(1, ge=1, le=16)
    border_color: Color = (0.0, 0.0, 0.0, 0.0)
    combine: Combine = "modulate"
    strength: float = Field(1.0, ge=0, le=16, allow_inf_nan=False)

    def animated(self) -> bool:
        return False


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


class SphereMapLayer(LayerBase):
    """Reflection mapping from eye-space normals (``normal``) or OpenGL's GL_SPHERE_MAP
    (``reflection``)."""

    effect: Literal["sphere_map"]
    address: Address = "edge"
    mode: Literal["normal", "reflection"] = "reflection"

    def reads(self) -> frozenset[str]:
        return frozenset({"normal"})


def _effect(value: Any) -> str | None:
    effect = value.get("effect") if isinstance(value, dict) else getattr(value, "effect", None)
    return f"~{effect}" if effect in ("matrix", "projector", "sphere_map") else None


Layer = Annotated[
    Annotated[MatrixLayer, Tag("~matrix")]
    | Annotated[ProjectorLayer, Tag("~projector")]
    | Annotated[SphereMapLayer, Tag("~sphere_map")],
    Discriminator(
        _effect,
        custom_error_type="effect",
        custom_error_message="must be one of 'matrix', 'projector', 'sphere_map'",
        custom_error_context={"field": "effect"},
    ),
]

# --------------------------------------------------------------------------- frames, output


class TimesFrames(Strict):
    times: list[FiniteFloat] = Field(min_length=1)


class CountFrames(Strict):
    count: int = Field(ge=1)
    fps: Positive = 24.0
    start: FiniteFloat = 0.0


Frames = Annotated[
    Annotated[TimesFrames, Tag("~times")] | Annotated[CountFrames, Tag("~count")],
    Discriminator(
        by_keys({"times": "~times", "count": "~count"}, "frames_kind"),
        custom_error_type="frames_kind",
        custom_error_message="must have 'times' or 'count'",
    ),
]


class ReportOptions(Strict):
    """What report.json holds beyond timings, work and QA. ``accuracy``: each rendered frame's
    error against the reference renderer (up to 8 frames, evenly spread; on a pixel subgrid
    when the frame is large: at most 2²⁰ reference samples a frame, 65536 pixels at the
    default 4 × 4 samples), and the time that took."""

    accuracy: bool = False
    accuracy_samples: int = Field(4, ge=1, le=8, description="reference samples per pixel side")


class Output(Strict):
    width: int = Field(256, ge=1)
    height: int = Field(256, ge=1)
    formats: list[Literal["png", "exr"]] = Field(default_factory=lambda: ["png"])  # type: ignore[arg-type]
    png_bits: Annotated[Literal[8, 16], IntegerOnly, IntegerSchema] = 8
    exr_type: Literal["half", "float"] = "half"
    background: Color = (0.0, 0.0, 0.0, 0.0)
    texcoords: Literal["npz", "json", "none"] = "npz"
    npz_compression: bool = Field(
        False,
        description="zlib-compress texcoords.npz: about half the bytes, several times the"
        " time (bench/export.py); off by default",
    )

    @model_validator(mode="after")
    def _size(self, info: ValidationInfo) -> Output:
        top = limits_of(info).output_side
        for name in ("width", "height"):
            if getattr(self, name) > top:
                raise fail(f"must be at most {top}", name)
        if len(set(self.formats)) != len(self.formats):
            raise fail("must not repeat a format", "formats")
        return self


def frame_bytes_per_pixel(output: Output, fmt: str) -> int:
    """Uncompressed bytes per pixel of one RGBA frame in ``fmt``."""
    if fmt == "png":
        return 4 * output.png_bits // 8
    return 4 * (2 if output.exr_type == "half" else 4)


class QualityKnobs(Strict):
    """What accuracy costs (DESIGN §7; measured in docs/accuracy-cost.md).

    - ``texgen_stage``: ``vertex`` computes coordinates per vertex and interpolates them (the
      fixed-function way); ``fragment`` interpolates the inputs (position, normal) and computes
      per pixel, which removes the sphere map's interpolation error on coarse meshes.
    - ``projective_divide``: ``fragment`` divides (s, t) by q per pixel (correct);
      ``vertex`` divides per vertex and interpolates the quotient: the affine artifact, shown
      for comparison.
    - ``msaa``: samples per pixel (clamped to what the GL offers; the report says what was used).
    - ``supersample``: render at 1×, 2× or 4× the size and box-filter down.
    - ``filter``: ``layer`` keeps each layer's own filter; otherwise overrides every layer's.
    - ``anisotropy``: overrides every layer's maximum anisotropy (``null`` keeps theirs).
    - ``coords_precision``: of the exported coordinates.
    """

    texgen_stage: Literal["vertex", "fragment"] = "vertex"
    projective_divide: Literal["fragment", "vertex"] = "fragment"
    msaa: Annotated[Literal[0, 2, 4, 8], IntegerOnly, IntegerSchema] = 4
    supersample: Annotated[Literal[1, 2, 4], IntegerOnly, IntegerSchema] = 1
    filter: Literal["layer", "nearest", "linear", "trilinear"] = "layer"
    anisotropy: int | None = Field(None, ge=1, le=16)
    coords_precision: Literal["f32", "f64"] = "f64"


PRESETS: dict[str, QualityKnobs] = {
    # cheapest: one sample, per-vertex texgen, bilinear without mipmaps, float32 export
    "draft": QualityKnobs(msaa=0, filter="linear", coords_precision="f32"),
    # the default: 4× MSAA, per-vertex texgen, each layer's own filter
    "balanced": QualityKnobs(msaa=4, coords_precision="f64"),
    # per-pixel texgen, 8× MSAA (or the most the GL has) and 2× supersampling, 16× anisotropy
    "exact": QualityKnobs(
        texgen_stage="fragment", msaa=8, supersample=2, anisotropy=16, coords_precision="f64"
    ),
}


# --------------------------------------------------------------------------- scene


def _list_or_object(list_tag: str, object_tag: str) -> Callable[[Any], str]:
    return lambda v: list_tag if isinstance(v, list | tuple) else object_tag


class Scene(Strict):
    """A render request."""

    mesh: Mesh
    model: Annotated[
        Annotated[TRS, Tag("~trs")] | Annotated[ModelMatrix, Tag("~matrix")],
        Discriminator(_list_or_object("~matrix", "~trs")),
    ] = Field(default_factory=TRS)
    camera: Camera = Field(default_factory=LookAtCamera)
    textures: dict[str, Texture] = Field(default_factory=dict)
    base_color: Color = (1.0, 1.0, 1.0, 1.0)
    layers: list[Layer] = Field(default_factory=list)
    frames: Frames = Field(default_factory=lambda: TimesFrames(times=[0.0]))
    output: Output = Field(default_factory=Output)
    report: ReportOptions = Field(default_factory=ReportOptions)
    quality: Annotated[
        Annotated[Literal["draft", "balanced", "exact"], Tag("~preset")]
        | Annotated[QualityKnobs, Tag("~knobs")],
        Discriminator(lambda v: "~preset" if isinstance(v, str) else "~knobs"),
    ] = "balanced"

    @field_validator("model")
    @classmethod
    def _affine_model(cls, v: TRS | Mat4) -> TRS | Mat4:
        if not isinstance(v, TRS):
            _affine4(v, "model")
        return v

    @model_validator(mode="after")
    def _cross(self, info: ValidationInfo) -> Scene:
        limits = limits_of(info)
        if len(self.layers) > limits.layers:
            raise fail(f"{len(self.layers)} layers exceed the limit of {limits.layers}", "layers")
        times = self.times()
        if len(times) > limits.frames:
            field = "frames/times" if isinstance(self.frames, TimesFrames) else "frames/count"
            raise fail(f"{len(times)} frames exceed the limit of {limits.frames}", field)
        pixels = 0
        for name, tex in self.textures.items():
            side = tex.size if isinstance(tex, BuiltinTexture | SphereMapFrom) else 0
            pixels += side * side
            if not name:
                raise fail("texture names must not be empty", "textures")
        if pixels > limits.texture_pixels:
            raise fail(
                f"{pixels} texture pixels exceed the limit of {limits.texture_pixels}", "textures"
            )
        ss = self.knobs().supersample
        side = max(self.output.width, self.output.height) * ss
        if side > limits.render_side:
            raise fail(
                f"the supersampled side {side} exceeds the limit of {limits.render_side}",
                "quality/supersample" if not isinstance(self.quality, str) else "quality",
            )
        self._work_budget(limits, len(times), ss)
        if isinstance(self.mesh, BuiltinMesh):
            v, t = self.mesh.counts()
            if v > limits.vertices or t > limits.triangles:
                raise fail(f"{v} vertices / {t} triangles exceed the limits", "mesh/subdivisions")
        for i, layer in enumerate(self.layers):
            if layer.texture not in self.textures:
                known = ", ".join(sorted(self.textures)) or "none"
                raise fail(
                    f"texture {layer.texture!r} is not defined (defined: {known})",
                    f"layers/{i}/texture",
                )
            if (
                isinstance(self.mesh, InlineMesh)
                and self.mesh.uvs is None
                and isinstance(layer, MatrixLayer)
                and layer.source == "uv"
            ):
                raise fail(f"layer {i} reads uvs but the mesh has none", "mesh/uvs")
        return self

    def _work_budget(self, limits: Limits, frames: int, ss: int) -> None:
        """Each limit holds alone; this bounds their product (DESIGN §9): the pixels rendered
        over all frames, and the uncompressed bytes of the frames written."""
        out = self.output
        pixels = out.width * out.height
        rendered = frames * pixels * ss * ss
        field = "frames/times" if isinstance(self.frames, TimesFrames) else "frames/count"
        if rendered > limits.work_pixels:
            raise fail(
                f"{frames} frames × {out.width}×{out.height} pixels"
                + (f" × supersample {ss}²" if ss > 1 else "")
                + f" = {rendered} pixels exceed the work budget of {limits.work_pixels}"
                " (TEXGEN_LIMIT_WORK_PIXELS)",
                field,
            )
        written = frames * pixels * sum(frame_bytes_per_pixel(out, f) for f in out.formats)
        if written > limits.output_bytes:
            raise fail(
                f"{frames} frames of {out.width}×{out.height} as {', '.join(out.formats)} are"
                f" {written} bytes uncompressed, over the budget of {limits.output_bytes}"
                " (TEXGEN_LIMIT_OUTPUT_BYTES)",
                field,
            )

    def knobs(self) -> QualityKnobs:
        return PRESETS[self.quality] if isinstance(self.quality, str) else self.quality

    def times(self) -> list[float]:
        f = self.frames
        if isinstance(f, TimesFrames):
            return list(f.times)
        return [f.start + i / f.fps for i in range(f.count)]

    def animated(self) -> bool:
        return any(layer.animated() for layer in self.layers)

    def asset_refs(self) -> list[tuple[str, str]]:
        """Every asset the scene names, as (JSON pointer of the ``asset`` field, id)."""
        refs = []
        if isinstance(self.mesh, AssetMesh):
            refs.append(("/mesh/asset", self.mesh.asset))
        for name, tex in self.textures.items():
            ptr = f"/textures/{escape(name)}"
            if isinstance(tex, SphereMapFrom):
                tex, ptr = tex.sphere_map_from, ptr + "/sphere_map_from"
            if isinstance(tex, AssetTexture):
                refs.append((ptr + "/asset", tex.asset))
        return refs


def canonical(scene: Scene) -> str:
    """The one JSON text of a validated scene (DESIGN §11): every field written, defaults
    included, keys sorted, no whitespace, floats in their shortest round-trip form. The job
    store keeps it, workers parse it, the result key hashes it; ``parse_scene_json`` of it
    gives the same scene back."""
    import json

    return json.dumps(
        scene.model_dump(mode="json"),
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=False,
        allow_nan=False,
    )


def parse_scene(data: Any, limits: Limits | None = None) -> Scene:
    """Validate a decoded JSON document; raise ``SceneError`` naming every bad field. The
    document goes through JSON text, so it is validated exactly as a request body is."""
    import json

    from schemas.errors import SceneError

    try:
        text = json.dumps(data, allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise SceneError.at("", f"not a JSON document: {exc}") from None
    return parse_scene_json(text, limits)


def parse_scene_json(text: str | bytes, limits: Limits | None = None) -> Scene:
    """Validate JSON text (strict types, see ``Strict``). ``NaN``/``Infinity`` literals parse
    to floats that the finite-number checks then reject, with their pointer."""
    from pydantic import ValidationError

    from schemas.errors import SceneError, from_validation_error

    try:
        return Scene.model_validate_json(text, context={"limits": limits or DEFAULT_LIMITS})
    except ValidationError as exc:
        bad_json = [e for e in exc.errors(include_url=False) if e["type"] == "json_invalid"]
        if bad_json:
            raise SceneError.at("", f"not valid JSON: {bad_json[0]['msg']}") from None
        raise from_validation_error(exc) from None


def scene_json_schema(
    limits: Limits | None = None, ref_template: str = "#/$defs/{model}"
) -> dict[str, Any]:
    """The Scene's JSON Schema with this service's limits as bounds (``maximum``,
    ``maxItems``, ``maxLength``), so the schema states what validation enforces. What a
    schema cannot state (cross references, products of limits, pose geometry, decoded file
    bytes) is checked by validation and answered with a pointer."""
    limits = limits or DEFAULT_LIMITS
    doc = Scene.model_json_schema(ref_template=ref_template)
    defs = doc.get("$defs", {})

    def prop(model: str, name: str) -> dict[str, Any]:
        schema: dict[str, Any] = (
            defs[model]["properties"][name] if model else doc["properties"][name]
        )
        for alt in schema.get("anyOf", []):  # an optional field: bound its non-null member
            if alt.get("type") != "null":
                member: dict[str, Any] = alt
                return member
        return schema

    data_chars = 4 * -(-limits.body_bytes // 3)
    prop("BuiltinMesh", "subdivisions")["maximum"] = limits.builtin_subdivisions
    for model in ("BuiltinTexture", "SphereMapFrom"):
        prop(model, "size")["maximum"] = limits.texture_side
    for name in ("width", "height"):
        prop("Output", name)["maximum"] = limits.output_side
    prop("Output", "formats")["uniqueItems"] = True
    prop("TimesFrames", "times")["maxItems"] = limits.frames
    prop("CountFrames", "count")["maximum"] = limits.frames
    prop("", "layers")["maxItems"] = limits.layers
    for name in ("positions", "normals", "uvs"):
        prop("InlineMesh", name)["maxItems"] = limits.vertices
    prop("InlineMesh", "positions")["minItems"] = 1
    prop("InlineMesh", "indices")["maxItems"] = limits.triangles
    prop("InlineMesh", "indices")["minItems"] = 1
    for model in ("FileMesh", "DataTexture"):
        prop(model, "data")["maxLength"] = data_chars
    return doc
