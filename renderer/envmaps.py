"""Environment-map layouts in float64 (DESIGN §12): each layout's lookup (direction → texel
coordinates), its inverse (texel → direction), bilinear sampling that never crosses a seam,
conversions between layouts, and each layout's texel solid angles.

Directions are unit (x, y, z) on the last axis. Texel arrays follow ``renderer.textures``: a 2D
map is (h, w, 4) with row 0 at t = 0 (the bottom of the image); a cube map is (6, n, n, 4) in
GL's face order +X, −X, +Y, −Y, +Z, −Z, row 0 at t = 0 of each face (the face image's top row).

- equirect: ``s = 0.5 + atan2(x, −z)/2π``, ``t = 0.5 + asin(y)/π`` (−Z at the centre);
- cube: GL 4.6 Table 8.19's face selection and (sc, tc, ma), ``(s, t) = ((sc, tc)/|ma| + 1)/2``;
  ties go to x, then y (GL leaves them to the implementation);
- dual_paraboloid: one 2N×N map, the +Z hemisphere left (h = 0), −Z right (h = 1), with
  ``(s_h, t_h) = 0.5 + 0.5 (±x, y)/(1 ± z)`` and ``s = (s_h + h)/2``; texels outside a half's
  disc hold the directions its formula continues to (past the rim), so filtering at the rim
  sees no edge;
- sphere: the GL sphere map seen down −Z: texel (x, y) = 2(s, t) − 1 stands for
  r = (2x n_z, 2y n_z, 2n_z² − 1) with n_z = sqrt(1 − x² − y²); outside the disc, the rim's.
"""

from __future__ import annotations

import math
from typing import get_args

import numpy as np
from numpy.typing import NDArray

from renderer.sampling import bilinear, sample_level
from schemas.texture import Layout, layout_shape

F64 = NDArray[np.float64]
Ints = NDArray[np.int64]
NO_BORDER = np.zeros(4)  # every lookup here clamps or wraps: no border colour is read

LAYOUTS: tuple[str, ...] = get_args(Layout)
# per face: (axis of ma, sign of ma, (axis, sign) of sc, (axis, sign) of tc) — Table 8.19
CUBE_FACES = (
    (0, 1, (2, -1), (1, -1)),
    (0, -1, (2, 1), (1, -1)),
    (1, 1, (0, 1), (2, 1)),
    (1, -1, (0, 1), (2, -1)),
    (2, 1, (0, 1), (1, -1)),
    (2, -1, (0, -1), (1, -1)),
)
EPS_DIR = 1e-300  # below this squared length a direction is "none"


def unit(v: F64, fallback: F64 | None = None) -> F64:
    """Unit vectors; a zero vector becomes ``fallback`` (default −Z), never NaN."""
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = length > math.sqrt(EPS_DIR)
    out = np.divide(v, length, out=np.zeros_like(v), where=ok)
    fb = np.array([0.0, 0.0, -1.0]) if fallback is None else fallback
    return np.asarray(np.where(ok, out, fb))


def rotate_y(theta_deg: float) -> F64:
    """R_y(−θ): turns directions so that a positive θ turns the environment counter-clockwise
    seen from +Y (the angle reduced modulo 360° first, exactly)."""
    a = -math.radians(math.fmod(theta_deg, 360.0))
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


# --------------------------------------------------------------------------- lookups


def equirect_st(d: F64) -> F64:
    """At the poles (x² + z² ≤ 1e-24) s is 0.5, as in the shader (atan2(0, 0) is left
    undefined by GLSL)."""
    pole = d[..., 0] ** 2 + d[..., 2] ** 2 <= 1e-24
    s = np.where(pole, 0.5, 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi))
    t = 0.5 + np.arcsin(np.clip(d[..., 1], -1.0, 1.0)) / math.pi
    return np.stack([s, t], axis=-1)


def cube_face(d: F64) -> Ints:
    a = np.abs(d)
    x_major = (a[..., 0] >= a[..., 1]) & (a[..., 0] >= a[..., 2])
    y_major = ~x_major & (a[..., 1] >= a[..., 2])
    axis = np.where(x_major, 0, np.where(y_major, 1, 2))
    negative = np.take_along_axis(d, axis[..., None], axis=-1)[..., 0] < 0
    return np.asarray(axis * 2 + negative, dtype=np.int64)


def cube_st(d: F64, face: Ints | None = None) -> tuple[F64, Ints]:
    """(s, t) on ``face`` (default: the face GL selects) of each direction. On a given face
    the formula continues past its edges (the projection onto that face's plane), as a
    gradient across an edge needs."""
    face = cube_face(d) if face is None else face
    st = np.zeros((*d.shape[:-1], 2))
    for f, (axis, sign, (sa, ss), (ta, ts)) in enumerate(CUBE_FACES):
        sel = face == f
        if not sel.any():
            continue
        v = d[sel]
        ma = np.maximum(sign * v[:, axis], 1e-12)  # ≥ 1/√3 on the face GL selects
        st[sel, 0] = (ss * v[:, sa] / ma + 1) / 2
        st[sel, 1] = (ts * v[:, ta] / ma + 1) / 2
    return st, face


def paraboloid_st(d: F64, half: Ints | None = None) -> tuple[F64, Ints]:
    """(s_h, t_h) within each direction's half (h = 0: z ≥ 0, +Z; h = 1: −Z)."""
    half = np.asarray(d[..., 2] < 0, dtype=np.int64) if half is None else half
    sign = 1.0 - 2.0 * half  # +1 front, −1 back
    den = np.maximum(1.0 + sign * d[..., 2], 1e-12)  # ≥ 1 on the direction's own half
    s = 0.5 + 0.5 * sign * d[..., 0] / den
    t = 0.5 + 0.5 * d[..., 1] / den
    return np.stack([s, t], axis=-1), half


def sphere_st(d: F64) -> F64:
    """GL_SPHERE_MAP's (s, t) of a reflected direction (viewer down −Z); r = −Z, the
    singular point, goes to the rim at (1, 0.5)."""
    m = 2 * np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (d[..., 2] + 1) ** 2)
    ok = m > 1e-12
    safe = np.where(ok, m, 1.0)
    s = np.where(ok, d[..., 0] / safe + 0.5, 1.0)
    t = np.where(ok, d[..., 1] / safe + 0.5, 0.5)
    return np.stack([s, t], axis=-1)


def lookup(mapping: str, d: F64) -> tuple[F64, Ints]:
    """(s_h, t_h) within the face or half, and the face (cube), half (dual paraboloid) or 0,
    of each unit direction."""
    if mapping == "cube":
        return cube_st(d)
    if mapping == "dual_paraboloid":
        return paraboloid_st(d)
    zero = np.zeros(d.shape[:-1], dtype=np.int64)
    return (equirect_st(d) if mapping == "equirect" else sphere_st(d)), zero


# --------------------------------------------------------------------------- inverses


def equirect_dir(s: F64, t: F64) -> F64:
    phi = (s - 0.5) * 2 * math.pi
    lat = (t - 0.5) * math.pi
    c = np.cos(lat)
    return np.stack([c * np.sin(phi), np.sin(lat), -c * np.cos(phi)], axis=-1)


def cube_dir(face: int | Ints, s: F64, t: F64) -> F64:
    """The unit direction of (s, t) on ``face`` (a point off the face projects from its
    plane)."""
    face = np.broadcast_to(np.asarray(face), np.shape(s))
    v = np.zeros((*np.shape(s), 3))
    sc, tc = 2 * s - 1, 2 * t - 1
    for f, (axis, sign, (sa, ss), (ta, ts)) in enumerate(CUBE_FACES):
        sel = face == f
        if not sel.any():
            continue
        v[sel, axis] = sign
        v[sel, sa] = ss * sc[sel]
        v[sel, ta] = ts * tc[sel]
    return unit(v)


def paraboloid_dir(half: int | Ints, s: F64, t: F64) -> F64:
    x, y = 2 * s - 1, 2 * t - 1
    rr = x * x + y * y
    sign = 1.0 - 2.0 * np.asarray(half, dtype=np.float64)
    d = np.stack([sign * 2 * x, 2 * y, sign * (1 - rr)], axis=-1) / (1 + rr)[..., None]
    return unit(d)


# --------------------------------------------------------------------------- sampling


def _cube_fetch(faces: F64, face: Ints, i: Ints, j: Ints) -> F64:
    """Texel (i, j) (column, row) of ``face``; one just off the face is fetched from the
    neighbouring face its centre's direction falls on (seamless, GL's
    TEXTURE_CUBE_MAP_SEAMLESS in spirit: a corner takes one of its three texels)."""
    n = faces.shape[1]
    off = (i < 0) | (i >= n) | (j < 0) | (j >= n)
    if off.any():
        face, i, j = face.copy(), i.copy(), j.copy()
        d = cube_dir(face[off], (i[off] + 0.5) / n, (j[off] + 0.5) / n)
        st, f2 = cube_st(d)
        face[off] = f2
        i[off] = np.clip(np.floor(st[:, 0] * n), 0, n - 1).astype(np.int64)
        j[off] = np.clip(np.floor(st[:, 1] * n), 0, n - 1).astype(np.int64)
    return np.asarray(faces[face, j, i])


def sample_cube(faces: F64, d: F64) -> F64:
    """Bilinear lookup of unit directions in a cube map, seamless across edges."""
    n = faces.shape[1]
    st, face = cube_st(d)
    return bilinear(st[:, 0] * n, st[:, 1] * n, lambda i, j: _cube_fetch(faces, face, i, j))


def sample_halves(img: F64, st: F64, half: Ints) -> F64:
    """Bilinear lookup of (s_h, t_h) within one half of a 2N×N map, clamped to that half:
    the halves are never mixed."""
    w = img.shape[1] // 2
    out = np.zeros((*st.shape[:-1], img.shape[-1]))
    for h in (0, 1):
        sel = half == h
        if sel.any():
            part = img[:, h * w : (h + 1) * w]
            out[sel] = sample_level(part, st[sel], True, "edge", NO_BORDER)
    return out


def sample_layout(layout: str, pixels: F64, d: F64) -> F64:
    """Bilinear lookup of unit directions (n, 3) in a map of ``layout``."""
    if layout == "cube":
        return sample_cube(pixels, d)
    if layout == "dual_paraboloid":
        st, half = paraboloid_st(d)
        return sample_halves(pixels, st, half)
    if layout == "equirect":
        return sample_level(pixels, equirect_st(d), True, ("repeat", "edge"), NO_BORDER)
    return sample_level(pixels, sphere_st(d), True, "edge", NO_BORDER)


# --------------------------------------------------------------------------- conversions


def texel_dirs(layout: str, shape: tuple[int, int, int], fx: F64, fy: F64, face: int = 0) -> F64:
    """Directions of points of a map's ``face`` (a cube's; else its one image): ``fx``/``fy``
    are fractional texel coordinates (column + u, row + v)."""
    _, h, w = shape
    s, t = fx / w, fy / h
    if layout == "cube":
        return cube_dir(face, s, t)
    if layout == "equirect":
        return equirect_dir(s, t)
    if layout == "dual_paraboloid":
        half = (s >= 0.5).astype(np.int64)
        return paraboloid_dir(half, 2 * s - half, t)
    c = np.stack([2 * s - 1, 2 * t - 1], axis=-1)
    rr = (c**2).sum(axis=-1)
    scale = np.where(rr <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(rr, 1e-300)))
    x, y = c[..., 0] * scale, c[..., 1] * scale
    nz = np.sqrt(np.clip(1.0 - x * x - y * y, 0.0, 1.0))
    return np.stack([2 * x * nz, 2 * y * nz, 2 * nz * nz - 1], axis=-1)


def supersampling(src_texels: int, dst_texels: int) -> int:
    """k × k points per target texel, so that shrinking averages the source's texels over each
    target texel's area (1 when the target has as many texels or more; at most 8)."""
    return int(min(8, max(1, math.ceil(math.sqrt(src_texels / dst_texels)))))


def convert(
    pixels: F64,
    src: str,
    dst: str,
    size: int,
    *,
    samples: int | None = None,
    chunk: int = 1 << 18,
) -> NDArray[np.float32]:
    """``pixels`` of layout ``src`` resampled into a ``dst`` map of ``size``, in float64:
    each target texel averages ``samples`` × ``samples`` stratified points of its area
    (default ``supersampling`` of the texel counts), each looked up bilinearly in the source.
    Returns (h, w, C), or (6, n, n, C) for a cube: float32 (what a texture stores; the
    arithmetic is float64, a chunk of rows at a time, so a map at the texture limit of 64 M
    texels peaks near its float32 size, not four times it)."""
    shape = layout_shape(dst, size)
    faces, h, w = shape
    k = samples or supersampling(int(np.prod(pixels.shape[:-1])), faces * h * w)
    offsets = (np.arange(k) + 0.5) / k
    out = np.zeros((faces, h, w, pixels.shape[-1]), dtype=np.float32)
    rows = max(1, chunk // max(1, w * k * k))
    for f in range(faces):
        for r0 in range(0, h, rows):
            r1 = min(h, r0 + rows)
            fy = (np.arange(r0, r1)[:, None] + offsets[None, :]).reshape(-1)
            fx = (np.arange(w)[:, None] + offsets[None, :]).reshape(-1)
            gy, gx = np.meshgrid(fy, fx, indexing="ij")
            d = texel_dirs(dst, shape, np.asarray(gx, np.float64), np.asarray(gy, np.float64), f)
            c = sample_layout(src, pixels, d.reshape(-1, 3))
            c = c.reshape(r1 - r0, k, w, k, -1).mean(axis=(1, 3))
            out[f, r0:r1] = c
    return out if dst == "cube" else out[0]


# --------------------------------------------------------------------------- texel areas


def _triangle_solid_angle(a: F64, b: F64, c: F64) -> F64:
    """Van Oosterom & Strackee: the solid angle of spherical triangles of unit vertices."""
    num = np.abs(np.einsum("...i,...i->...", a, np.cross(b, c)))
    den = (
        1
        + np.einsum("...i,...i->...", a, b)
        + np.einsum("...i,...i->...", b, c)
        + np.einsum("...i,...i->...", c, a)
    )
    return np.asarray(2 * np.arctan2(num, den))


def texel_solid_angles(layout: str, size: int) -> F64:
    """The solid angle of each texel a lookup can land on (faces, h, w), computed from its
    corners' directions (two spherical triangles); texels a lookup never reaches (a sphere
    map's or a paraboloid half's corners outside the disc) are NaN."""
    shape = layout_shape(layout, size)
    faces, h, w = shape
    gy, gx = np.meshgrid(np.arange(h + 1.0), np.arange(w + 1.0), indexing="ij")
    if layout == "dual_paraboloid":
        # per half, so its corners do not straddle the middle column
        out = np.full(shape, np.nan)
        n = w // 2
        for half in (0, 1):
            cy, cx = np.meshgrid(np.arange(h + 1.0), np.arange(n + 1.0), indexing="ij")
            d = paraboloid_dir(half, cx / n, cy / h)
            area = _quad_areas(d)
            c = (np.arange(n) + 0.5) / n * 2 - 1
            r = (np.arange(h) + 0.5) / h * 2 - 1
            inside = (c[None, :] ** 2 + r[:, None] ** 2) <= 1
            out[0, :, half * n : (half + 1) * n] = np.where(inside, area, np.nan)
        return out
    out = np.stack([_quad_areas(texel_dirs(layout, shape, gx, gy, f)) for f in range(faces)])
    if layout == "sphere":
        c = (np.arange(size) + 0.5) / size * 2 - 1
        # only texels wholly inside the disc: the rim's ring is the singular point
        edge = np.abs(c) + 1.0 / size
        inside = (edge[None, :] ** 2 + edge[:, None] ** 2) <= 1
        out[0] = np.where(inside, out[0], np.nan)
    return out


def _quad_areas(d: F64) -> F64:
    a, b, c, e = d[:-1, :-1], d[:-1, 1:], d[1:, 1:], d[1:, :-1]
    return _triangle_solid_angle(a, b, c) + _triangle_solid_angle(a, c, e)


def solid_angle_spread(layout: str, size: int) -> float:
    """max / min texel solid angle over the texels a lookup reaches."""
    area = texel_solid_angles(layout, size)
    return float(np.nanmax(area) / np.nanmin(area))


__all__ = [
    "LAYOUTS",
    "convert",
    "cube_dir",
    "cube_face",
    "cube_st",
    "equirect_dir",
    "equirect_st",
    "layout_shape",
    "lookup",
    "paraboloid_dir",
    "paraboloid_st",
    "rotate_y",
    "sample_layout",
    "solid_angle_spread",
    "sphere_st",
    "texel_solid_angles",
    "unit",
]
