"""DESIGN §8 around each singularity, in the float64 math, with Hypothesis.

Every property asserts finiteness, then the mask, then continuity: a bounded change of the
output for a bounded change of the input wherever the math itself is continuous.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from renderer import texgen
from renderer import transforms as tf
from renderer.constants import EPS_M, EPS_N, EPS_Q

SETTINGS = settings(max_examples=150, deadline=None)
unit = st.floats(-1.0, 1.0, allow_nan=False)
angle = st.floats(0.0, 2 * math.pi, allow_nan=False)
tiny = st.floats(-1e-7, 1e-7, allow_nan=False)


def projector(eye: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    view = tf.look_at(eye, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    texmat = tf.texture_bias() @ tf.perspective(60.0, 1.0, 0.1, 50.0) @ view
    return texmat, view, tf.normal_matrix(view)


@SETTINGS
@given(x=unit, y=unit, d=tiny)
@example(x=0.0, y=0.0, d=0.0)
@example(x=1.0, y=-1.0, d=-1e-300)
def test_points_within_1e7_of_the_projector_plane(x: float, y: float, d: float) -> None:
    """q = 0 on the projector's plane (z = eye z here, the projector looks down −z): points
    a hair either side stay finite, are masked exactly where q ≤ EPS_Q, and q moves by at
    most |row q| · |Δp| between neighbours."""
    eye = (0.0, 0.0, 2.0)
    texmat, view, _ = projector(eye)
    p = np.array([[x * 5, y * 5, 2.0 + d], [x * 5, y * 5, 2.0 + d + 1e-7]])
    stq, valid = texgen.projector_coords(
        p, None, texmat, view, None, orthographic=False, backface="none", depth_clip=False
    )
    assert np.isfinite(stq).all()
    np.testing.assert_array_equal(valid, stq[:, 3] > EPS_Q)
    row_q = np.linalg.norm(texmat[3, :3])
    assert abs(stq[1, 3] - stq[0, 3]) <= row_q * 1e-7 * (1 + 1e-9)


@SETTINGS
@given(theta=angle, eps=st.floats(1e-9, 1e-7), sign=st.sampled_from([-1.0, 1.0]))
def test_normals_within_1e7_of_grazing(theta: float, eps: float, sign: float) -> None:
    """A normal turned ``eps`` rad from perpendicular to the direction to the projector is
    front-facing exactly when it leans towards it; its coordinates do not depend on it."""
    eye = np.array([0.0, 0.0, 3.0])
    texmat, view, pn = projector((0.0, 0.0, 3.0))
    p = np.array([[math.cos(theta) * 0.5, math.sin(theta) * 0.5, 0.0]])
    to_eye = (eye - p[0]) / np.linalg.norm(eye - p[0])
    side = np.cross(to_eye, [math.cos(theta + 1), math.sin(theta + 1), 0.3])
    side /= np.linalg.norm(side)
    n = (math.cos(eps) * side + sign * math.sin(eps) * to_eye)[None]
    stq, valid = texgen.projector_coords(
        p, n, texmat, view, pn, orthographic=False, backface="normal", depth_clip=False
    )
    assert np.isfinite(stq).all()
    assert bool(valid[0]) == (sign > 0)
    bare, _ = texgen.projector_coords(
        p, None, texmat, view, None, orthographic=False, backface="none", depth_clip=False
    )
    np.testing.assert_array_equal(stq, bare)


def sphere_st(n: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    eye = np.eye(4)
    return texgen.sphere_map_coords(p, n, eye, np.eye(3), mode="reflection")


@SETTINGS
@given(phi=angle, delta=st.floats(0.0, 1e-7))
@example(phi=0.0, delta=0.0)
def test_sphere_map_near_r_equals_minus_z(phi: float, delta: float) -> None:
    """With the viewer looking down −z at a point on the axis, r = (0, 0, −1) for a normal
    perpendicular to the view: m = 0. Normals within 1e-7 of that stay finite, land on or
    inside the unit disc of the map, and are masked where m < EPS_M; the fallback's point is
    the rim towards r_xy, so st moves by less than the normal's angle would suggest × 1."""
    n = np.array([[math.cos(phi), math.sin(phi), delta]])
    n /= np.linalg.norm(n)
    p = np.array([[0.0, 0.0, -3.0]])
    st_, valid = sphere_st(n, p)
    assert np.isfinite(st_).all()
    radius = np.linalg.norm(st_ - 0.5)
    assert radius <= 0.5 + 1e-12
    u = np.array([0.0, 0.0, -1.0])
    r = u - 2 * n[0] * (n[0] @ u)
    m = 2 * math.sqrt(r[0] ** 2 + r[1] ** 2 + (r[2] + 1) ** 2)
    assert bool(valid[0]) == (m >= EPS_M)
    if not valid[0]:
        assert abs(radius - 0.5) < 1e-12  # the rim
    # the rim point is continuous in phi: a small turn moves it by at most that angle / 2
    n2 = np.array([[math.cos(phi + 1e-6), math.sin(phi + 1e-6), delta]])
    st2, _ = sphere_st(n2 / np.linalg.norm(n2), p)
    assert np.linalg.norm(st2 - st_) <= 0.5 * 1e-6 * 4 + 4 * delta + 1e-9


@SETTINGS
@given(
    x=unit,
    y=unit,
    z=st.floats(0.01, 1.0),
    scale=st.floats(1e-30, 1e30),
)
@example(x=0.0, y=0.0, z=0.01, scale=1e-30)
def test_normal_length_does_not_matter_zero_is_masked(
    x: float, y: float, z: float, scale: float
) -> None:
    """Scaling a normal by 1e-30 … 1e30 changes nothing while it stays longer than EPS_N;
    shorter, it counts as zero: masked, and finite."""
    n = np.array([[x, y, z]])
    p = np.array([[0.2, -0.1, -3.0]])
    a, va = sphere_st(n, p)
    b, vb = sphere_st(n * scale, p)
    assert np.isfinite(b).all()
    if np.linalg.norm(n * scale) > 10 * EPS_N:
        np.testing.assert_allclose(a, b, atol=1e-12)
        assert va[0] == vb[0]
    elif np.linalg.norm(n * scale) < EPS_N:
        assert not vb[0]
    zero, vz = sphere_st(np.zeros((1, 3)), p)
    assert np.isfinite(zero).all() and not vz[0]


@SETTINGS
@given(
    log_cond=st.floats(0.0, 12.0),
    a1=angle,
    a2=angle,
    nx=unit,
    ny=unit,
    nz=unit,
)
def test_normal_matrix_up_to_condition_1e12(
    log_cond: float, a1: float, a2: float, nx: float, ny: float, nz: float
) -> None:
    """Model matrices U·diag(1, √c⁻¹, c⁻¹)·V with condition c up to 1e12: the normal matrix is
    finite, its largest entry is 1, and the transformed normal's direction matches the
    inverse transpose's to 1e-16 × c × 8 rad (cofactors lose no more than that)."""
    c = 10.0**log_cond
    u = tf.trs((0, 0, 0), (math.degrees(a1), 30.0, 0.0), (1, 1, 1))[:3, :3]
    v = tf.trs((0, 0, 0), (0.0, math.degrees(a2), 45.0), (1, 1, 1))[:3, :3]
    d = np.array([1.0, c**-0.5, 1.0 / c])
    m3 = u @ np.diag(d) @ v
    m = np.eye(4)
    m[:3, :3] = m3
    nm = tf.normal_matrix(m)
    assert np.isfinite(nm).all()
    assert abs(np.abs(nm).max() - 1.0) < 1e-12
    n = np.array([nx, ny, nz])
    if np.linalg.norm(n) < 1e-3:
        return
    got = nm @ n
    want = u @ np.diag(1.0 / d) @ v @ n  # (U D V)^-T = U D^-1 V for rotations U, V: exact
    if np.linalg.norm(want) == 0:
        return
    angle_rad = math.atan2(np.linalg.norm(np.cross(got, want)), got @ want)
    assert angle_rad <= 8 * 1e-16 * c + 1e-12


@SETTINGS
@given(t=st.floats(0.0, 1e7), speed=st.floats(-10.0, 10.0))
@example(t=1e7, speed=0.1)
@example(t=5e-324, speed=-2.0)  # -1e-323 mod 1 rounds to 1.0 (found by Hypothesis)
def test_scroll_times_up_to_1e7_seconds(t: float, speed: float) -> None:
    """The uv matrix's translation is reduced modulo the period in float64, so after 1e7 s
    it is in [0, 1) and a frame step of 1/60 s moves it by speed/60 (mod 1) to within a few
    float64 ulps of speed · t (≈ 5e-9 texture widths at 1e8, far below a texel)."""
    from renderer.effects.matrix import uv_matrix
    from schemas.layers import MatrixLayer

    layer = MatrixLayer(effect="matrix", texture="t", scroll_per_s=(speed, 0.0))
    a, b = uv_matrix(layer, t), uv_matrix(layer, t + 1 / 60)
    assert 0.0 <= a[0, 2] < 1.0 and np.isfinite(a).all()
    step = (b[0, 2] - a[0, 2]) % 1.0
    want = (speed / 60) % 1.0
    assert min(abs(step - want), 1 - abs(step - want)) <= 4 * np.spacing(
        max(1.0, abs(speed) * (t + 1))
    )


@SETTINGS
@given(offset=st.floats(-1e7, 1e7), dx=st.floats(-1.0, 1.0))
def test_coordinates_1e7_from_the_origin(offset: float, dx: float) -> None:
    """A mesh 1e7 from the origin is centred before the float32 upload: the centred
    positions keep their local detail (1e-6 apart stays 1e-6 apart in float32 to 1e-12 × …)
    and projector coordinates computed from the centred form match the raw float64 ones."""
    from renderer.meshes import Mesh

    pos = np.array([[offset + dx, 1.0, -2.0], [offset + dx + 1e-6, 1.0, -2.0], [offset, 0, 0]])
    mesh = Mesh(pos, np.tile([0.0, 0.0, 1.0], (3, 1)), None, np.array([[0, 1, 2]]), False)
    centred = (pos - mesh.center).astype(np.float32)
    assert abs(float(centred[1, 0]) - float(centred[0, 0]) - 1e-6) < 1e-7
    model_c = tf.translate(mesh.center)
    texmat, view, _ = projector((offset + 2.0, 2.0, 3.0))
    raw, _ = texgen.projector_coords(
        pos, None, texmat, view, None, orthographic=False, backface="none", depth_clip=False
    )
    cen, _ = texgen.projector_coords(
        pos - mesh.center,
        None,
        texmat @ model_c,
        view @ model_c,
        None,
        orthographic=False,
        backface="none",
        depth_clip=False,
    )
    assert np.isfinite(cen).all()
    scale = np.abs(raw).max() + 1.0
    np.testing.assert_allclose(cen, raw, atol=1e-15 * scale * (abs(offset) + 1) * 64)


@SETTINGS
@given(near=st.floats(1e-9, 1e-3), far=st.floats(1e3, 1e15), fov=st.floats(1e-6, 179.999))
@example(near=1e-9, far=1e15, fov=1e-6)
@example(near=1e-9, far=1e15, fov=179.999)
def test_frustum_extremes_stay_finite(near: float, far: float, fov: float) -> None:
    proj = tf.perspective(fov, 1.0, near, far)
    assert np.isfinite(proj).all()
    view = tf.look_at((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    texmat = tf.texture_bias() @ proj @ view
    p = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 3.0], [0.0, 0.0, 4.0]])
    stq, valid = texgen.projector_coords(
        p, None, texmat, view, None, orthographic=False, backface="none", depth_clip=True
    )
    assert np.isfinite(stq).all()
    assert not valid[2] and not valid[3]  # on the projector's plane, and behind it
