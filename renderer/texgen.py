"""Per-vertex texture-coordinate generation in float64: the reference the GL path is tested
against. Conventions: ``renderer.transforms``. Thresholds: ``renderer.constants``.

Every function takes per-vertex arrays (components on the last axis) and composed float64
matrices, and returns ``(coords, valid)``; coordinates are always finite.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from renderer.constants import EPS_M, EPS_N, EPS_Q, EPS_RIM

F64 = NDArray[np.float64]
Mask = NDArray[np.bool_]


def homogeneous(p: F64) -> F64:
    return np.concatenate([p, np.ones((*p.shape[:-1], 1))], axis=-1)


def apply(m: F64, p: F64) -> F64:
    """``m @ [p, 1]`` for every row of ``p`` (n, 3) — or of ``p`` (n, 4) already
    homogeneous, so a caller transforming the same points several times makes [p, 1] once —
    keeping the 4 components."""
    return (p if p.shape[-1] == 4 else homogeneous(p)) @ m.T


def norm(v: F64) -> F64:
    """|v| over the last axis, bit for bit ``np.linalg.norm(v, axis=-1)`` (its sum of squares
    runs left to right: ((x² + y²) + z²)), over columns: 2–3× faster for (n, 2) and (n, 3)."""
    if v.ndim != 2 or v.shape[1] not in (2, 3):
        return np.asarray(np.linalg.norm(v, axis=-1))
    total = v[:, 0] * v[:, 0]
    total += v[:, 1] * v[:, 1]
    if v.shape[1] == 3:
        total += v[:, 2] * v[:, 2]
    return np.sqrt(total, out=total)


def safe_normalize(v: F64, eps: float = EPS_N) -> tuple[F64, Mask]:
    """Unit vectors, and where the input was shorter than ``eps``: zero and not ok (the
    division runs everywhere, then those rows are zeroed: 4× faster than ``where=``)."""
    length = norm(v)[..., None]
    ok = length[..., 0] > eps
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.divide(v, length)
    if not ok.all():
        out[~ok] = 0.0
    return out, ok


def matrix_coords(source: F64, k: F64) -> tuple[F64, Mask]:
    """The texture-matrix effect: ``(s', t') = K · [x, y, z, 1]`` with ``K`` (2, 4) = the uv
    matrix composed with the source selection (see ``renderer.effects.matrix``).

    source : (n, 4) float64 — the source vector, already homogeneous.
    """
    st = source @ k.T
    return st, np.ones(len(source), dtype=bool)


def projector_coords(
    positions: F64,
    normals: F64 | None,
    texmat: F64,
    projview: F64,
    projnormal: F64 | None,
    *,
    orthographic: bool,
    backface: str,
    depth_clip: bool,
) -> tuple[F64, Mask]:
    """Projective texturing: ``(s, t, r, q) = texmat · [p, 1]`` with ``texmat = B·P·L·M``.

    positions : (n, 3) object space, or (n, 4) with w = 1.
    projview : (4, 4) ``L · M`` (object → projector view space, where the projector sits at
        the origin looking down −Z; L is rigid, so angles there are world angles).
    projnormal : (3, 3) normal matrix of ``L · M``.
    backface : ``normal`` masks where the surface faces away from the projector
        (``dot(n, normalize(eye − p)) ≤ 0``; the forward axis for orthographic), ``lighting``
        where a parallel light along the projector axis has a Lambert term of 0, ``none``
        masks nothing.
    Valid where q > EPS_Q, front-facing, and (with depth_clip) r/q within [0, 1].
    """
    stq = apply(texmat, positions)
    q = stq[:, 3]
    valid = q > EPS_Q
    if backface != "none":
        assert normals is not None and projnormal is not None
        n, n_ok = safe_normalize(normals @ projnormal.T)
        if backface == "normal" and not orthographic:
            to_eye, _ = safe_normalize(-apply(projview, positions)[:, :3])
            facing = np.einsum("ij,ij->i", n, to_eye)
        else:
            facing = n[:, 2]
        valid &= n_ok & (facing > 0)
    if depth_clip:
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = np.where(q > EPS_Q, stq[:, 2] / np.where(q > EPS_Q, q, 1.0), -1.0)
        valid &= (depth >= 0) & (depth <= 1)
    return stq, valid


def lambert(normals: F64, projnormal: F64) -> F64:
    """The ``lighting`` fix's Lambert term max(0, n · axis) in projector view space."""
    n, _ = safe_normalize(normals @ projnormal.T)
    return np.maximum(n[:, 2], 0.0)


def projector_distance(positions: F64, projview: F64, *, orthographic: bool) -> F64:
    """The distance from the projector's eye (orthographic: along its forward axis, −z in
    its view space) of each point."""
    pv = apply(projview, positions)[:, :3]
    return np.asarray(-pv[:, 2] if orthographic else np.linalg.norm(pv, axis=1))


def falloff(distance: F64, mode: str, reach: float) -> F64:
    """DESIGN §13: ``linear`` 1 − d/R clamped to [0, 1]; ``inverse_square`` (R/d)², 1 within
    R (so d → 0 is finite); ``none`` 1."""
    if mode == "linear":
        return np.asarray(np.clip(1.0 - distance / reach, 0.0, 1.0))
    if mode == "inverse_square":
        k = reach / np.maximum(distance, reach)  # in [0, 1]: squares of 1e150 overflow
        return np.asarray(k * k)
    return np.ones(len(distance))


def edge_fade(st: F64, softness: float) -> F64:
    """DESIGN §13: 1 inside, falling linearly to 0 at the frustum's edge over ``softness`` of
    its half-width, per axis, the two multiplied (1 everywhere where softness is 0)."""
    if softness <= 0:
        return np.ones(len(st))
    inner = np.clip((1.0 - np.abs(2.0 * st - 1.0)) / softness, 0.0, 1.0)
    return np.asarray(inner[:, 0] * inner[:, 1])


def sphere_map_coords(
    positions: F64, normals: F64, modelview: F64, normal_eye: F64, *, mode: str
) -> tuple[F64, Mask]:
    """Sphere mapping from eye-space normals (``positions`` (n, 3), or (n, 4) with w = 1).

    ``normal``: ``s = 0.5 + 0.5 n_x``, ``t = 0.5 + 0.5 n_y`` (the article's form).
    ``reflection``: OpenGL's GL_SPHERE_MAP: ``u = normalize(p_eye)``, ``r = u − 2n(n·u)``,
    ``m = 2 sqrt(r_x² + r_y² + (r_z + 1)²)``, ``(s, t) = r_xy / m + 0.5``. Where m < EPS_M the
    coordinate is the rim point towards (r_x, r_y), else towards (n_x, n_y), else (1, 0), and
    not valid. A zero normal is not valid either.
    """
    n, n_ok = safe_normalize(normals @ normal_eye.T)
    if mode == "normal":
        return 0.5 + 0.5 * n[:, :2], n_ok
    p = apply(modelview, positions)[:, :3]
    u, u_ok = safe_normalize(p)
    if not u_ok.all():
        u[~u_ok] = (0.0, 0.0, -1.0)
    r = u - 2.0 * n * np.einsum("ij,ij->i", n, u)[:, None]
    m = 2.0 * np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2 + (r[:, 2] + 1.0) ** 2)
    ok = m >= EPS_M
    st = np.zeros((len(p), 2))
    np.divide(r[:, :2], m[:, None], out=st, where=ok[:, None])  # no boolean gather
    st += 0.5
    bad = ~ok
    if bad.any():
        st[bad] = 0.5 + 0.5 * rim_direction(r[bad, :2], n[bad, :2])
    return st, ok & n_ok


def rim_direction(rxy: F64, nxy: F64) -> F64:
    """Unit 2D directions: of ``rxy``, else of ``nxy``, else (1, 0) (lengths ≤ 1e-15 count
    as zero, as in the shader)."""
    d, ok = safe_normalize(rxy, eps=EPS_RIM)
    dn, ok_n = safe_normalize(nxy, eps=EPS_RIM)
    d[~ok] = dn[~ok]
    d[~ok & ~ok_n] = (1.0, 0.0)
    return d
