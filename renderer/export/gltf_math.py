"""glTF's conventions from Texgen's (DESIGN §2, §15), as pure float64 functions: texture
space flipped (F), texture transforms decomposed and keyed, affine poses as T · R · S, GL
projections as glTF cameras, and what float32 (glTF's storage) can hold."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from renderer.transforms import trs_of

F64 = NDArray[np.float64]

F32_MAX = float(np.finfo(np.float32).max)
FLIP = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])
"""F: GL texture space (t up) ↔ glTF's (v down); its own inverse. glTF's texture matrix of
a GL-convention 3×3 A is F · A · F."""


def fits(a: ArrayLike) -> bool:
    """Whether every value is finite and within float32's range (what glTF stores)."""
    v = np.asarray(a, dtype=np.float64)
    return bool(v.size == 0 or (np.all(np.isfinite(v)) and np.abs(v).max() <= F32_MAX))


def transform_keys(transforms: tuple[F64, ...]) -> dict[str, F64]:
    """Per key, the transform's offset (VEC2), rotation (unwrapped, SCALAR) and scale (VEC2),
    for the properties that change between keys."""
    parts = [trs_of(a) for a in transforms]
    if any(p is None for p in parts):
        raise ValueError("a texture matrix with shear has no KHR_texture_transform")
    offsets = np.array([(FLIP @ a @ FLIP)[:2, 2] for a in transforms])
    rotation = np.unwrap(np.array([p[1] for p in parts if p is not None]))
    scales = np.array([p[2] for p in parts if p is not None])
    out = {}
    for name, values in (("offset", offsets), ("rotation", rotation), ("scale", scales)):
        # one that changes by more than rounding between keys (a decomposed constant scale
        # differs in its last bits)
        if np.ptp(values, axis=0).max() > 1e-12 * max(1.0, float(np.abs(values).max())):
            out[name] = np.asarray(values, dtype=np.float64)
    return out


def decompose(m: F64) -> tuple[F64, F64, F64] | None:
    """(translation, rotation quaternion x y z w, scale) of an affine 4×4 = T · R · S, or None
    where it has shear or a projective row (a glTF node cannot hold it)."""
    if np.any(m[3] != (0.0, 0.0, 0.0, 1.0)):
        return None
    lin = m[:3, :3]
    top = float(np.abs(lin).max())
    if not top > 0:
        return None
    with np.errstate(over="ignore"):  # beyond float64: inf, refused by the caller's range check
        scale = np.linalg.norm(lin / top, axis=0) * top
    if not np.all(scale > 0) or not np.all(np.isfinite(scale)):
        return None
    if np.linalg.det(lin) < 0:
        scale[0] = -scale[0]
    rot = lin / scale
    if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6:
        return None
    r4 = np.eye(4)
    r4[:3, :3] = rot
    from trimesh import transformations as tt  # imported here: trimesh takes ~1.4 s to import

    w, x, y, z = tt.quaternion_from_matrix(r4)  # type: ignore[no-untyped-call]
    q = np.array([x, y, z, w]) / math.sqrt(w * w + x * x + y * y + z * z)
    return m[:3, 3].copy(), q, scale


def camera_of_projection(proj: F64) -> dict[str, Any] | None:
    """A glTF camera object of a GL projection matrix (symmetric perspective or orthographic,
    as ``renderer.transforms`` builds them), or None where glTF cannot hold it."""
    p = proj
    off = [p[0, 1], p[0, 2], p[1, 0], p[1, 2], p[2, 0], p[2, 1], p[0, 3], p[1, 3]]
    if np.any(np.abs(off) > 1e-12) or p[0, 0] <= 0 or p[1, 1] <= 0:
        return None
    if tuple(p[3]) == (0.0, 0.0, -1.0, 0.0):
        a, b = float(p[2, 2]), float(p[2, 3])  # (n + f)/(n − f), 2nf/(n − f)
        if a in (1.0, -1.0):  # an infinite far (or near) plane: glTF's zfar must be finite
            return None
        near, far = b / (a - 1.0), b / (a + 1.0)
        if not (0 < near < far and math.isfinite(far)):
            return None
        lens = {
            "yfov": 2.0 * math.atan(1.0 / p[1, 1]),
            "aspectRatio": float(p[1, 1] / p[0, 0]),
            "znear": float(near),
            "zfar": float(far),
        }
        return {"type": "perspective", "perspective": lens}
    if tuple(p[3]) == (0.0, 0.0, 0.0, 1.0) and p[2, 2] < 0:
        # glOrtho: p22 = −2/(f − n), p23 = −(f + n)/(f − n)
        near, far = (p[2, 3] + 1.0) / p[2, 2], (p[2, 3] - 1.0) / p[2, 2]
        if not 0 <= near < far:
            return None
        lens = {"xmag": float(1.0 / p[0, 0]), "ymag": float(1.0 / p[1, 1]),
                "znear": float(near), "zfar": float(far)}  # fmt: skip
        return {"type": "orthographic", "orthographic": lens}
    return None


def lens_values(camera: dict[str, Any]) -> list[float]:
    """A glTF camera object's numbers (field or magnifications, aspect, near, far)."""
    return [float(v) for v in camera[camera["type"]].values()]
