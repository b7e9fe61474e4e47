"""Shared field types and checks of every request model (DESIGN §2): the strict base model,
finite vectors and matrices, frustum ranges, integer choices, the limits a validator reads, and
the one validator for "at most the limit".

Unions are told apart by a callable discriminator whose tags start with ``~``, so validation
errors point at request fields only (``schemas.errors`` drops the tags).
"""

from __future__ import annotations

import base64
import binascii
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    FiniteFloat,
    GetCoreSchemaHandler,
    ValidationInfo,
)
from pydantic_core import PydanticCustomError, core_schema

from schemas.limits import DEFAULT_LIMITS, Limits

Vec2 = tuple[FiniteFloat, FiniteFloat]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Vec4 = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
Mat3 = tuple[Vec3, Vec3, Vec3]
Mat4 = tuple[Vec4, Vec4, Vec4, Vec4]
# A colour channel (linear light, HDR allowed) within what a half-float texture or EXR holds:
# a base colour of 1e61 would be infinite in every float32 frame (DESIGN §24)
HALF_MAX = 65504.0
Channel = Annotated[float, Field(ge=-HALF_MAX, le=HALF_MAX, allow_inf_nan=False)]
Color = tuple[Channel, Channel, Channel, Channel]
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


def decode_base64(value: str, limit: int) -> bytes:
    if len(value) * 3 // 4 > limit:
        raise fail(f"decoded data would exceed the {limit}-byte limit")
    try:
        return base64.b64decode(value, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise fail(f"is not valid base64: {exc}") from None


@dataclass(frozen=True)
class AtMost:
    """A field's annotation: at most the limit ``Limits.<limit>`` of the validating service.
    Validation reads the limit from the context (``limits_of``); ``scene_json_schema`` writes
    it as the field's ``maximum``. The one validator for "at most the limit"."""

    limit: str

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.with_info_after_validator_function(self.check, handler(source))

    def check(self, value: int, info: ValidationInfo) -> int:
        top = getattr(limits_of(info), self.limit)
        if value > top:
            raise fail(f"must be at most {top}")
        return value


@dataclass(frozen=True)
class Base64Text:
    """A field's annotation: base64 text that decodes, to at most the body limit
    (``Limits.body_bytes``) of bytes."""

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.with_info_after_validator_function(self.check, handler(source))

    def check(self, value: str, info: ValidationInfo) -> str:
        decode_base64(value, limits_of(info).body_bytes)
        return value


def bounded_fields(root: type[BaseModel]) -> Iterator[tuple[str, str, AtMost]]:
    """(model name, field name, bound) of every ``AtMost`` field of ``root`` and the models
    its fields refer to, each model once."""
    seen: set[type[BaseModel]] = set()
    todo: list[type[BaseModel]] = [root]
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        for name, info in model.model_fields.items():
            for meta in info.metadata:
                if isinstance(meta, AtMost):
                    yield model.__name__, name, meta
            todo.extend(_models_in(info.annotation))


def _models_in(annotation: Any) -> Iterator[type[BaseModel]]:
    from typing import get_args

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
        return
    for arg in get_args(annotation):
        yield from _models_in(arg)


AssetId = Annotated[
    str,
    Field(
        pattern=r"^[0-9a-f]{64}$",
        description="the sha256 (hex) of an asset uploaded with POST /v1/assets",
    ),
]


def affine4(m: Mat4, what: str) -> Mat4:
    if tuple(m[3]) != (0.0, 0.0, 0.0, 1.0):
        raise fail(f"{what} must be affine: its last row must be [0, 0, 0, 1]", at="3")
    return m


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
