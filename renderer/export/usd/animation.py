"""A texture matrix as ``UsdTransform2d`` over the frames (DESIGN §26).

USD's node computes ``result = in · scale · rotate + translation`` (rotation in degrees,
counter-clockwise, about the origin) in USD's st space, which has t up as GL's: so a Texgen
uv matrix A = T(o) · R(θ) · S(s) is translation o, rotation θ, scale s — no flip (glTF's
F · A · F is not needed here). Keys are the carrier's matrices (translations already
unwrapped, ``renderer.effects.matrix.unwrapped``); rotations are unwrapped here in time
order, so that interpolating between time samples turns the short way the motion turns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pxr import Gf, Sdf, Usd, UsdShade

from renderer.export.usd.stage import f32
from renderer.transforms import trs_of

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Keys:
    """Per key: translation (k, 2), rotation in degrees (k,), scale (k, 2)."""

    translation: F64
    rotation: F64
    scale: F64

    def __len__(self) -> int:
        return len(self.rotation)


def transform_keys(transforms: tuple[F64, ...], codes: list[float]) -> Keys:
    """The UsdTransform2d parameters of each key matrix (one per time code, or one)."""
    parts = [trs_of(a) for a in transforms]
    if any(p is None for p in parts):
        raise ValueError("a texture matrix with shear has no UsdTransform2d")
    translation = np.array([p[0] for p in parts if p is not None], dtype=np.float64)
    radians = np.array([p[1] for p in parts if p is not None], dtype=np.float64)
    scale = np.array([p[2] for p in parts if p is not None], dtype=np.float64)
    if len(radians) > 1:  # unwrapped along the time codes (which need not be in list order)
        order = np.argsort(np.asarray(codes[: len(radians)]), kind="stable")
        radians[order] = np.unwrap(radians[order])
    return Keys(translation, np.degrees(radians), scale)


def _changes(values: F64) -> bool:
    """Whether a parameter changes by more than rounding between keys."""
    return bool(np.ptp(values, axis=0).max() > 1e-12 * max(1.0, float(np.abs(values).max())))


def author_transform2d(
    shader: UsdShade.Shader, keys: Keys, codes: list[float], pointer: str
) -> list[str]:
    """The node's translation, rotation and scale: frame 0's as the default value (importers
    such as Blender's read only defaults) and, for each that changes, a time sample at each
    frame's time code. Returns the names of the animated inputs."""
    f32(np.concatenate([keys.translation.ravel(), keys.rotation, keys.scale.ravel()]),
        pointer, "the texture transform")  # fmt: skip
    inputs = (
        ("translation", Sdf.ValueTypeNames.Float2, keys.translation),
        ("rotation", Sdf.ValueTypeNames.Float, keys.rotation),
        ("scale", Sdf.ValueTypeNames.Float2, keys.scale),
    )
    animated = []
    for name, type_name, values in inputs:
        attr = shader.CreateInput(name, type_name).GetAttr()
        attr.Set(_value(values[0]))
        if len(values) > 1 and _changes(values):
            animated.append(name)
            for code, v in zip(codes, values, strict=True):
                attr.Set(_value(v), Usd.TimeCode(code))
    return animated


def _value(v: F64 | np.float64) -> float | Gf.Vec2f:
    a = np.asarray(v, dtype=np.float64)
    return float(a) if a.ndim == 0 else Gf.Vec2f(float(a[0]), float(a[1]))
