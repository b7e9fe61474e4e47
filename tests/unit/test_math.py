"""Texgen math against hand-computed values, and its properties."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from renderer import texgen
from renderer import transforms as tf
from renderer.constants import EPS_M, EPS_Q

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, 3, elements=finite)


def test_figure_5_5_1_rotation_45_and_translation_half() -> None:
    # The article's Figure 5.5.1: the texture matrix rotates (s, t) by 45° about the origin
    # and translates by 0.5. Corner (1, 0) goes to (cos45 + .5, sin45 + .5).
    a = tf.uv_transform(offset=(0.5, 0.5), rotate_deg=45, center=(0.0, 0.0))
    c = math.sqrt(0.5)
    src = np.array([[0, 0, 0, 1], [1, 0, 0, 1], [0, 1, 0, 1], [1, 1, 0, 1.0]])
    k = np.zeros((2, 4))
    k[:, :2], k[:, 3] = a[:2, :2], a[:2, 2]
    st_, valid = texgen.matrix_coords(src, k)
    expected = [[0.5, 0.5], [c + 0.5, c + 0.5], [-c + 0.5, c + 0.5], [0.5, 2 * c + 0.5]]
    np.testing.assert_allclose(st_, expected, atol=1e-15)
    assert valid.all()


def test_uv_transform_about_center_keeps_center() -> None:
    a = tf.uv_transform(rotate_deg=123, scaling=(3, 0.5))
    np.testing.assert_allclose(a @ [0.5, 0.5, 1], [0.5, 0.5, 1], atol=1e-15)


def test_projector_known_pose_maps_known_points() -> None:
    # Projector at (0, 0, 5) looking at the origin, fov 90°, aspect 1: the point (1, 1, 0) at
    # depth 5 maps to s = t = 0.5 + 0.5 · (1 / 5) / tan(45°) = 0.6, q = 5.
    view = tf.look_at([0, 0, 5], [0, 0, 0], [0, 1, 0])
    proj = tf.perspective(90, 1, 1, 10)
    tm = tf.texture_bias() @ proj @ view
    pts = np.array([[0, 0, 0], [1, 1, 0], [-5, 0, 0], [0, 0, 4.0]])
    stq, valid = texgen.projector_coords(
        pts, None, tm, view, None, orthographic=False, backface="none", depth_clip=False
    )
    s = stq[:, 0] / stq[:, 3]
    t = stq[:, 1] / stq[:, 3]
    np.testing.assert_allclose(stq[:, 3], [5, 5, 5, 1])
    np.testing.assert_allclose(s, [0.5, 0.6, 0.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(t, [0.5, 0.6, 0.5, 0.5], atol=1e-15)
    assert valid.all()


def test_projector_behind_is_masked_and_q_negative() -> None:
    view = tf.look_at([0, 0, 5], [0, 0, 0], [0, 1, 0])
    tm = tf.texture_bias() @ tf.perspective(60, 1, 0.1, 10) @ view
    pts = np.array([[0, 0, 6.0], [0, 0, 5.0], [0, 0, 5 - 1e-7]])
    stq, valid = texgen.projector_coords(
        pts, None, tm, view, None, orthographic=False, backface="none", depth_clip=False
    )
    assert stq[0, 3] < 0 and stq[1, 3] == 0 and 0 < stq[2, 3] <= EPS_Q
    assert not valid.any()


@settings(max_examples=200, deadline=None)
@given(p=vec3, eye=vec3, target=vec3)
@example(p=np.zeros(3), eye=np.array([0, 0, 1.0]), target=np.zeros(3))
def test_q_sign_follows_the_projector_plane(
    p: np.ndarray, eye: np.ndarray, target: np.ndarray
) -> None:
    forward = target - eye
    if np.linalg.norm(forward) < 1e-3 or np.linalg.norm(np.cross(forward, [0, 1, 0])) < 1e-3:
        return
    view = tf.look_at(eye, target, [0, 1, 0])
    tm = tf.texture_bias() @ tf.perspective(50, 1.3, 0.1, 100) @ view
    q = texgen.apply(tm, p[None])[0, 3]
    side = float(np.dot(p - eye, forward / np.linalg.norm(forward)))
    if abs(side) > 1e-6 * (1 + np.abs(p).max() + np.abs(eye).max()):
        assert np.sign(q) == np.sign(side)
        np.testing.assert_allclose(q, side, rtol=1e-9, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(n=vec3, p=vec3, mode=st.sampled_from(["normal", "reflection"]))
@example(n=np.array([0, 0, 1.0]), p=np.array([0, 0, 1.0]), mode="reflection")  # r = (0,0,-1)
@example(n=np.zeros(3), p=np.array([0, 0, -1.0]), mode="reflection")
@example(n=np.zeros(3), p=np.zeros(3), mode="normal")
def test_sphere_map_in_unit_square_and_finite(n: np.ndarray, p: np.ndarray, mode: str) -> None:
    view = tf.look_at([0, 0, 3], [0, 0, 0], [0, 1, 0])
    st_, valid = texgen.sphere_map_coords(p[None], n[None], view, tf.normal_matrix(view), mode=mode)
    assert np.isfinite(st_).all()
    assert (st_ >= -1e-12).all() and (st_ <= 1 + 1e-12).all()
    if np.linalg.norm(n) == 0:
        assert not valid[0]


def test_sphere_map_singularity_gives_rim_point_not_valid() -> None:
    # u = (0, 0, −1) and a grazing normal n ⟂ u give r = u = (0, 0, −1): m = 0. The rim point
    # lies towards r.xy = 0, so towards n.xy; with no normal at all, towards (1, 0).
    eye_space = np.eye(4)
    n = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, 0]])
    p = np.array([[0, 0, -2.0]] * 3)
    st_, valid = texgen.sphere_map_coords(p, n, eye_space, np.eye(3), mode="reflection")
    np.testing.assert_allclose(st_, [[1.0, 0.5], [0.5, 0.0], [1.0, 0.5]], atol=1e-15)
    assert not valid.any()


def test_sphere_map_rim_fallback_is_continuous() -> None:
    # n = (cos τ, 0, sin τ): r = (sin 2τ, 0, −cos 2τ), m = 4 sin τ, s = (1 + cos τ) / 2 → 1,
    # the rim point (1, 0.5) the fallback gives at τ = 0.
    eye_space = np.eye(4)
    p = np.array([[0, 0, -2.0]])
    for tau in [1e-1, 1e-3, 1e-5, 1e-7, 0.0]:
        n = np.array([[np.cos(tau), 0.0, np.sin(tau)]])
        st_, valid = texgen.sphere_map_coords(p, n, eye_space, np.eye(3), mode="reflection")
        np.testing.assert_allclose(st_[0], [(1 + np.cos(tau)) / 2, 0.5], atol=1e-6)
        assert valid[0] == (4 * np.sin(tau) >= EPS_M)


@settings(max_examples=200, deadline=None)
@example(m=np.full((3, 3), 2.22507386e-313))
@given(m=arrays(np.float64, (3, 3), elements=st.floats(-10, 10)))
def test_normal_matrix_is_inverse_transpose_where_invertible(m: np.ndarray) -> None:
    nm = tf.normal_matrix(np.pad(m, ((0, 1), (0, 1))))  # under np.seterr(all="raise")
    with np.errstate(all="ignore"):  # LAPACK's det of subnormal entries: only for the check
        det = np.linalg.det(m)
    assert np.isfinite(nm).all()
    if abs(det) > 1e-3 and np.linalg.cond(m) < 1e6:
        inv_t = np.linalg.inv(m).T
        scale = np.abs(inv_t).max()
        np.testing.assert_allclose(nm, inv_t / scale, atol=1e-9)


def test_normal_matrix_of_singular_and_mirror() -> None:
    flat = tf.scale([1, 1, 0])
    nm = tf.normal_matrix(flat)
    np.testing.assert_allclose(nm @ [0, 0, 1], [0, 0, 1])  # squashed z keeps its normal
    mirror = tf.scale([-1, 1, 1])
    nm = tf.normal_matrix(mirror)
    # a mirrored outward normal stays outward: (1,0,0) at x=1 maps to x=-1, normal (-1,0,0)
    np.testing.assert_allclose(nm @ [1, 0, 0], [-1, 0, 0])


def test_look_at_and_perspective_conventions() -> None:
    view = tf.look_at([1, 2, 3], [1, 2, 0], [0, 1, 0])
    np.testing.assert_allclose(view @ [1, 2, 0, 1], [0, 0, -3, 1])
    proj = tf.perspective(90, 1, 1, 3)
    near = proj @ [0, 0, -1, 1]
    far = proj @ [0, 0, -3, 1]
    assert np.isclose(near[2] / near[3], -1) and np.isclose(far[2] / far[3], 1)
    ortho = tf.orthographic(-1, 1, -1, 1, 1, 3)
    np.testing.assert_allclose(ortho @ [1, 1, -1, 1], [1, 1, -1, 1])
    np.testing.assert_allclose(tf.frustum(-1, 1, -1, 1, 1, 3), proj)


def test_reduce_translation_keeps_fraction_for_huge_scroll() -> None:
    a = tf.uv_transform(offset=(0.1 * 1e6 + 0.25, 0.0))
    r = tf.reduce_translation(a, 1.0)
    assert 0 <= r[0, 2] < 1
    np.testing.assert_allclose(r[0, 2], 0.25, atol=1e-9)


def test_eps_constants() -> None:
    assert EPS_Q == 1e-6 and EPS_M == 1e-6
