"""The scene: what a render request says (DESIGN §4), assembled from the concept modules
(``schemas/mesh.py``, ``camera.py``, ``texture.py``, ``layers/``, ``frames.py``, ``output.py``,
``quality.py``); its canonical JSON text, parsing, and its JSON Schema with a service's limits.
Conventions are those of DESIGN §2.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import (
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from schemas.base import Color, Mat4, Strict, affine4, bounded_fields, fail, limits_of
from schemas.camera import TRS, Camera, LookAtCamera, ModelMatrix, Orbit
from schemas.errors import SceneError, escape, from_validation_error
from schemas.expect import Expect
from schemas.frames import CountFrames, Frames, TimesFrames
from schemas.layers import Layer
from schemas.limits import DEFAULT_LIMITS, Limits
from schemas.mesh import AssetMesh, BuiltinMesh, InlineMesh, Mesh
from schemas.names import KeysBounded, Labels, TextureName
from schemas.output import MASK_LAYERS, Output, ReportOptions, frame_bytes_per_pixel
from schemas.quality import PRESETS, QualityKnobs
from schemas.strict_json import check_unique_keys
from schemas.texture import (
    FACES,
    AssetTexture,
    BuiltinTexture,
    Convert,
    CubeFaces,
    DataTexture,
    SphereMapFrom,
    Texture,
    is_cube,
)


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
    textures: Annotated[dict[TextureName, Texture], KeysBounded()] = Field(default_factory=dict)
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
    labels: Labels = Field(default_factory=dict)
    expect: Expect | None = Field(
        None,
        description="a render test (DESIGN §25): references per frame, a metric, thresholds;"
        " like labels, not render input (a cached render is compared again)",
    )

    @field_validator("model")
    @classmethod
    def _affine_model(cls, v: TRS | Mat4) -> TRS | Mat4:
        if not isinstance(v, TRS):
            affine4(v, "model")
        return v

    @model_validator(mode="after")
    def _cross(self, info: ValidationInfo) -> Scene:
        """The rules between fields, each its own method, checked in this order: the first
        one broken is the error."""
        limits = limits_of(info)
        self._layer_count(limits)
        times = self._frame_count(limits)
        self._texture_budget(limits)
        ss = self._render_side(limits)
        self._work_budget(limits, len(times), ss)
        self._builtin_mesh_size(limits)
        for i, layer in enumerate(self.layers):
            self._layer_texture(i, layer)
            self._layer_reads(i, layer)
        self._bake_rules()
        self._expected_frames(len(times))
        return self

    def _expected_frames(self, frames: int) -> None:
        """Every reference names a frame of this job."""
        for k in self.expect.frames() if self.expect is not None else []:
            if k >= frames:
                raise fail(f"the job has {frames} frames (0–{frames - 1}): no frame {k}",
                           "expect", f"references/{k}")  # fmt: skip

    def _layer_count(self, limits: Limits) -> None:
        """At most ``limits.layers`` layers, and at most ``MASK_LAYERS`` when a mask is asked."""
        if len(self.layers) > limits.layers:
            raise fail(f"{len(self.layers)} layers exceed the limit of {limits.layers}", "layers")
        if self.report.mask and len(self.layers) > MASK_LAYERS:
            raise fail(
                f"mask.png holds {MASK_LAYERS} layers, not {len(self.layers)}", "report/mask"
            )

    def _frame_count(self, limits: Limits) -> list[float]:
        """A turntable names one time or one per frame; at most ``limits.frames`` frames."""
        orbit = self.orbit()
        named = len(self.frame_times())
        if orbit is not None and named not in (1, orbit.frames):
            raise fail(
                f"frames names {named} times: a turntable of {orbit.frames} frames takes one"
                f" time, or {orbit.frames}",
                "camera/orbit/frames",
            )
        times = self.times()
        if len(times) > limits.frames:
            field = "frames/times" if isinstance(self.frames, TimesFrames) else "frames/count"
            raise fail(f"{len(times)} frames exceed the limit of {limits.frames}", field)
        return times

    def _texture_budget(self, limits: Limits) -> None:
        """Each texture's references hold and a conversion fits ``limits.texture_side``; all
        the textures' pixels fit ``limits.texture_pixels``."""
        pixels = 0
        for name, tex in self.textures.items():
            side = tex.size if isinstance(tex, BuiltinTexture | SphereMapFrom) else 0
            pixels += side * side
            if isinstance(tex, Convert):
                faces, h, w = tex.shape()
                pixels += faces * h * w
                if w > limits.texture_side:
                    raise fail(
                        f"a {tex.to} map of size {tex.size} is {w} texels wide, over the limit"
                        f" of {limits.texture_side}",
                        f"textures/{escape(name)}/size",
                    )
            self._texture_refs(name, tex)
        if pixels > limits.texture_pixels:
            raise fail(
                f"{pixels} texture pixels exceed the limit of {limits.texture_pixels}", "textures"
            )

    def _render_side(self, limits: Limits) -> int:
        """The supersampled output side fits ``limits.render_side``; gives the supersample."""
        ss = self.knobs().supersample
        side = max(self.output.width, self.output.height) * ss
        if side > limits.render_side:
            raise fail(
                f"the supersampled side {side} exceeds the limit of {limits.render_side}",
                "quality/supersample" if not isinstance(self.quality, str) else "quality",
            )
        return ss

    def _builtin_mesh_size(self, limits: Limits) -> None:
        """A builtin mesh's vertex and triangle counts fit the limits."""
        if isinstance(self.mesh, BuiltinMesh):
            v, t = self.mesh.counts()
            if v > limits.vertices or t > limits.triangles:
                raise fail(f"{v} vertices / {t} triangles exceed the limits", "mesh/subdivisions")

    def _layer_texture(self, i: int, layer: Layer) -> None:
        """Layer ``i`` names a texture that exists and is a cube map exactly when it samples one."""
        if layer.texture not in self.textures:
            known = ", ".join(sorted(self.textures)) or "none"
            raise fail(
                f"texture {layer.texture!r} is not defined (defined: {known})",
                f"layers/{i}/texture",
            )
        cube = is_cube(self.textures[layer.texture])
        if cube != layer.samples_cube():
            why = (
                "a cube map; this layer samples a 2D image"
                if cube
                else "not a cube map; this layer samples a cube map"
            )
            raise fail(f"texture {layer.texture!r} is {why}", f"layers/{i}/texture")

    def _layer_reads(self, i: int, layer: Layer) -> None:
        """An inline mesh has the uvs layer ``i`` reads."""
        if isinstance(self.mesh, InlineMesh) and self.mesh.uvs is None and "uv" in layer.reads():
            raise fail(f"layer {i} reads uvs but the mesh has none", "mesh/uvs")

    def _bake_rules(self) -> None:
        """Each bake names an existing layer, and an inline mesh has uvs to bake into."""
        for k, bake in enumerate(self.output.bake):
            if bake.layer >= len(self.layers):
                raise fail(
                    f"there is no layer {bake.layer} (the scene has {len(self.layers)})",
                    f"output/bake/{k}/layer",
                )
        if self.output.bake and isinstance(self.mesh, InlineMesh) and self.mesh.uvs is None:
            raise fail(
                "output.bake needs mesh uvs: give them, or 'generate' to unwrap with xatlas",
                "mesh/uvs",
            )

    def _texture_refs(self, name: str, tex: Texture) -> None:
        """The textures a cube map or a conversion names exist and are of the right kind."""
        ptr = f"textures/{escape(name)}"
        if isinstance(tex, CubeFaces):
            for face, ref in zip(FACES, tex.cube_faces.names(), strict=True):
                src = self.textures.get(ref)
                if not isinstance(src, BuiltinTexture | DataTexture | AssetTexture):
                    why = "is not defined" if src is None else "is not an image texture"
                    raise fail(f"texture {ref!r} {why}", f"{ptr}/cube_faces/{face}")
        elif isinstance(tex, Convert):
            src = self.textures.get(tex.convert)
            if src is None or isinstance(src, Convert):
                why = "is not defined" if src is None else "is itself a conversion"
                raise fail(f"texture {tex.convert!r} {why}", f"{ptr}/convert")
            if is_cube(src) != (tex.from_ == "cube"):
                what = "a cube map" if is_cube(src) else "a 2D image"
                raise fail(f"is {tex.from_!r} but {tex.convert!r} is {what}", f"{ptr}/from")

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
        written += sum(
            b.shape[0] * b.shape[1] * frame_bytes_per_pixel(out, b.format) for b in out.bake
        )
        if written > limits.output_bytes:
            raise fail(
                f"{frames} frames of {out.width}×{out.height} as {', '.join(out.formats)} are"
                f" {written} bytes uncompressed, over the budget of {limits.output_bytes}"
                " (TEXGEN_LIMIT_OUTPUT_BYTES)",
                field,
            )

    def knobs(self) -> QualityKnobs:
        return PRESETS[self.quality] if isinstance(self.quality, str) else self.quality

    def frame_times(self) -> list[float]:
        """The times ``frames`` names."""
        f = self.frames
        if isinstance(f, TimesFrames):
            return list(f.times)
        return [f.start + i / f.fps for i in range(f.count)]

    def fps(self) -> float:
        """An animation's frame rate: ``output.fps``, else ``frames.fps``, else 24."""
        if self.output.fps is not None:
            return self.output.fps
        return self.frames.fps if isinstance(self.frames, CountFrames) else 24.0

    def orbit(self) -> Orbit | None:
        return self.camera.orbit if isinstance(self.camera, LookAtCamera) else None

    def times(self) -> list[float]:
        """The time of each frame the job renders. A turntable renders ``orbit.frames``
        frames: all at the one time ``frames`` names, or at its times, one per frame."""
        times = self.frame_times()
        orbit = self.orbit()
        if orbit is not None and len(times) == 1:
            return times * orbit.frames
        return times

    def animated(self) -> bool:
        """Whether frames differ: a layer animates, or the camera orbits."""
        return self.orbit() is not None or any(layer.animated() for layer in self.layers)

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
    included, keys sorted, no whitespace, floats in their shortest round-trip form; ``labels``
    only when there are some (so a scene without labels reads as it did before they
    existed). The job store keeps it and workers parse it; ``parse_scene_json`` of it gives
    the same scene back."""
    data = scene.model_dump(mode="json", by_alias=True)
    if not data["labels"]:
        del data["labels"]
    if data["expect"] is None:
        del data["expect"]
    return _dumps(data)


def render_canonical(scene: Scene) -> str:
    """``canonical(scene)`` without its ``labels`` and ``expect``: the text of what decides
    the render, which the result key hashes, so scenes that differ only in labels or in what
    they expect share a result (DESIGN §11, §25)."""
    return _dumps(scene.model_dump(mode="json", by_alias=True, exclude={"labels", "expect"}))


def _dumps(data: Any) -> str:
    return json.dumps(
        data, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    )


def parse_scene(data: Any, limits: Limits | None = None) -> Scene:
    """Validate a decoded JSON document; raise ``SceneError`` naming every bad field. The
    document goes through JSON text, so it is validated exactly as a request body is."""
    try:
        text = json.dumps(data, allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise SceneError.at("", f"not a JSON document: {exc}") from None
    return _validate_json(text, limits)  # a decoded document has no duplicate keys


def parse_scene_json(text: str | bytes, limits: Limits | None = None) -> Scene:
    """Validate JSON text (strict types, see ``Strict``); a key given twice in an object is
    an error at its pointer (``schemas.strict_json``). ``NaN``/``Infinity`` literals parse
    to floats that the finite-number checks then reject, with their pointer."""
    check_unique_keys(text)
    return _validate_json(text, limits)


def _validate_json(text: str | bytes, limits: Limits | None) -> Scene:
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
    for model, name, bound in bounded_fields(Scene):
        prop(model, name)["maximum"] = getattr(limits, bound.limit)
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
