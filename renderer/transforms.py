"""Matrix constructors and the normal matrix.

Conventions (DESIGN §2), stated once for the renderer:

* float64 throughout; arrays have their components on the last axis.
* Column vectors: ``p' = M @ p``; a 4×4 matrix has its translation in ``M[:3, 3]``; a chain
  reads right to left (``B @ P @ L @ M`` applies ``M`` first).
* Right-handed spaces, +Y up; cameras and projectors look down −Z of their own view space;
  clip space and NDC are OpenGL's (x, y, z in [−1, 1]).
* Texture space is OpenGL's: (0, 0) is the bottom-left of the image, t grows upward.
* Angles are in degrees; a positive angle turns counter-clockwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


def translate(v: ArrayLike) -> F64:
    m = np.eye(4)
    m[:3, 3] = np.asarray(v, dtype=np.float64)
    return m


def scale(v: ArrayLike) -> F64:
    m = np.eye(4)
    m[[0, 1, 2], [0, 1, 2]] = np.asarray(v, dtype=np.float64)
    return m


def rotate_axis(axis: int, deg: float) -> F64:
    """Rotation by ``deg`` about coordinate axis 0, 1 or 2 (right-hand rule)."""
    a = math.radians(math.fmod(deg, 360.0))
    c, s = math.cos(a), math.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(4)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def trs(translation: ArrayLike, rotate_deg: Sequence[float], scaling: ArrayLike) -> F64:
    """``T · Rz · Ry · Rx · S``."""
    rx, ry, rz = rotate_deg
    return (
        translate(translation)
        @ rotate_axis(2, rz)
        @ rotate_axis(1, ry)
        @ rotate_axis(0, rx)
        @ scale(scaling)
    )


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike) -> F64:
    """View matrix: ``eye`` to the origin, looking down −Z with ``up`` towards +Y."""
    e = np.asarray(eye, dtype=np.float64)
    t = np.asarray(target, dtype=np.float64)
    u0 = np.asarray(up, dtype=np.float64)
    # Where a difference or a norm's squares could overflow (or underflow), in units of the
    # largest coordinate, as the schema's pose check; ordinary inputs take the plain path (the
    # same bits as before: tests/unit/test_png_export.py)
    scale = max(1.0, float(np.abs(e).max()), float(np.abs(t).max()))
    top = float(np.abs(u0).max())
    if scale > 1e150 or not 1e-150 < top < 1e150:
        f = t / scale - e / scale
        u0 = u0 / max(top, np.finfo(np.float64).tiny)
    else:
        f = t - e
    nf = np.linalg.norm(f)
    if not nf > 0:
        raise ValueError("look_at: eye and target coincide")
    f = f / nf
    s = np.cross(f, u0)
    ns = np.linalg.norm(s)
    if not ns > 0:
        raise ValueError("look_at: up is parallel to the view direction")
    s = s / ns
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ e
    return m


def frustum(left: float, right: float, bottom: float, top: float, near: float, far: float) -> F64:
    """OpenGL's glFrustum."""
    m = np.zeros((4, 4))
    m[0, 0] = 2 * near / (right - left)
    m[1, 1] = 2 * near / (top - bottom)
    m[0, 2] = (right + left) / (right - left)
    m[1, 2] = (top + bottom) / (top - bottom)
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -2 * far * near / (far - near)
    m[3, 2] = -1.0
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> F64:
    """OpenGL's gluPerspective. Row 3 is (0, 0, −1, 0): w = −z_view, the depth in front."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic(
    left: float, right: float, bottom: float, top: float, near: float, far: float
) -> F64:
    """OpenGL's glOrtho. w = 1."""
    m = np.eye(4)
    m[0, 0] = 2 / (right - left)
    m[1, 1] = 2 / (top - bottom)
    m[2, 2] = -2 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


def texture_bias() -> F64:
    """``B = T(0.5, 0.5, 0.5) · S(0.5, 0.5, 0.5)``: clip space [−1, 1] to texture [0, 1]."""
    return translate([0.5, 0.5, 0.5]) @ scale([0.5, 0.5, 0.5])


def uv_transform(
    *,
    offset: Sequence[float] = (0.0, 0.0),
    rotate_deg: float = 0.0,
    scaling: Sequence[float] = (1.0, 1.0),
    center: Sequence[float] = (0.5, 0.5),
) -> F64:
    """The 3×3 ``T(center + offset) · R(rotate_deg) · S(scale) · T(−center)``."""
    a = math.radians(math.fmod(rotate_deg, 360.0))
    c, s = math.cos(a), math.sin(a)
    cx, cy = center
    t1 = np.array([[1, 0, cx + offset[0]], [0, 1, cy + offset[1]], [0, 0, 1.0]])
    r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    sc = np.diag([scaling[0], scaling[1], 1.0])
    t0 = np.array([[1, 0, -cx], [0, 1, -cy], [0, 0, 1.0]])
    return np.asarray(t1 @ r @ sc @ t0, dtype=np.float64)


def trs_of(a: F64) -> tuple[F64, float, F64] | None:
    """(offset, rotation θ, scale) with the 3×3 affine uv matrix ``a`` = T(offset) · R(θ) ·
    S(scale), R(θ) counter-clockwise — ``uv_transform``'s form with the centre folded into the
    offset — or None where its 2×2 part has shear (columns not orthogonal)."""
    m = a[:2, :2]
    sx = float(np.hypot(m[0, 0], m[1, 0]))
    theta = float(np.arctan2(m[1, 0], m[0, 0])) if sx > 0 else float(np.arctan2(-m[0, 1], m[1, 1]))
    c, s = np.cos(theta), np.sin(theta)
    sy = float(-s * m[0, 1] + c * m[1, 1])
    rebuilt = np.array([[c * sx, -s * sy], [s * sx, c * sy]])
    if np.abs(rebuilt - m).max() > 1e-9 * max(1.0, float(np.abs(m).max())):
        return None
    return a[:2, 2].copy(), theta, np.array([sx, sy])


def reduce_translation(a: F64, period: float) -> F64:
    """A 3×3 affine uv matrix with its translation reduced modulo ``period`` (in float64).

    Under ``repeat`` (period 1) or ``mirror`` (period 2) addressing, shifting every coordinate
    by a whole period samples the same texels, so a huge scroll offset costs no precision.
    """
    out = a.copy()
    reduced = np.mod(out[:2, 2], period)
    # a tiny negative offset rounds to the period itself (np.mod(-1e-17, 1.0) == 1.0): the
    # same texels as 0, and the range stays [0, period)
    out[:2, 2] = np.where(reduced >= period, 0.0, reduced)
    return out


def cofactor3(m: F64) -> F64:
    """The cofactor matrix of a 3×3 (equals det · inverse transpose where invertible)."""
    c = np.empty((3, 3))
    c[0] = np.cross(m[1], m[2])
    c[1] = np.cross(m[2], m[0])
    c[2] = np.cross(m[0], m[1])
    return c


def normal_matrix(m: F64) -> F64:
    """Cofactor of the upper 3×3 times sign(det), scaled to a largest entry of 1.

    Normals are normalised after it, so the positive scale changes nothing but keeps float32
    away from overflow and underflow; a mirroring matrix does not flip normals; a singular
    matrix still has one (det = 0: the cofactor alone), zero only where every 2×2 minor is.
    """
    a = np.asarray(m, dtype=np.float64)[:3, :3]
    c = cofactor3(a)
    det = float(a[0] @ c[0])  # cofactor expansion: no LAPACK, exact sign for tiny entries
    if det < 0:
        c = -c
    big = float(np.abs(c).max())
    return np.asarray(c / big if big > 0 else c, dtype=np.float64)


def inverse_affine(m: F64) -> F64 | None:
    """The inverse of an affine 4×4: exact for a rigid one (R^T, −R^T t), general otherwise
    (beyond float64: inf, for the caller's range checks); None for a singular one (a view
    that flattens the world has no camera pose)."""
    r = m[:3, :3]
    if np.abs(r.T @ r - np.eye(3)).max() < 1e-12 and np.all(m[3] == (0.0, 0.0, 0.0, 1.0)):
        out = np.eye(4)
        out[:3, :3] = r.T
        with np.errstate(over="ignore", invalid="ignore"):
            out[:3, 3] = -(r.T @ m[:3, 3])
        return out
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            return np.asarray(np.linalg.inv(m), dtype=np.float64)
    except np.linalg.LinAlgError:
        return None
