"""glTF's conventions as pure functions (renderer/export/gltf_math.py), without node or a
browser: poses decomposed and rebuilt, rigid inverses, cameras of GL projections, the flip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from trimesh import transformations as tt

from renderer import transforms as tf
from renderer.export.gltf_math import (
    FLIP,
    camera_of_projection,
    decompose,
    fits,
    transform_keys,
)

angle = st.floats(-720, 720)
size = st.floats(0.01, 100)


def rebuilt(t: np.ndarray, q: np.ndarray, s: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    m = tt.quaternion_matrix([w, x, y, z])
    m[:3, :3] = m[:3, :3] * s
    m[:3, 3] = t
    return np.asarray(m)


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)),
    st.tuples(angle, angle, angle),
    st.tuples(size, size, size),
    st.booleans(),
)
def test_trs_decomposes_and_rebuilds(t, r, s, mirror) -> None:  # type: ignore[no-untyped-def]
    scale = (-s[0] if mirror else s[0], s[1], s[2])
    m = tf.trs(t, r, scale)
    parts = decompose(m)
    assert parts is not None
    assert np.allclose(rebuilt(*parts), m, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(m).max()))
    assert math.isclose(float(np.linalg.norm(parts[1])), 1.0)


def test_shear_and_projective_rows_do_not_decompose() -> None:
    shear = np.eye(4)
    shear[0, 1] = 0.5
    assert decompose(shear) is None
    projective = np.eye(4)
    projective[3, 2] = -1.0
    assert decompose(projective) is None
    assert decompose(np.zeros((4, 4)) + np.diag([0, 0, 0, 1.0])) is None


def test_rigid_inverse_is_exact_and_general_inverse_otherwise() -> None:
    view = tf.look_at([1, 2, 3], [0, 0, 0], [0, 1, 0])
    inv = tf.inverse_affine(view)
    assert inv is not None
    assert np.allclose(inv @ view, np.eye(4), atol=1e-14)
    assert np.array_equal(inv[:3, 3], -(view[:3, :3].T @ view[:3, 3]))
    scaled = tf.scale([2, 3, 4]) @ view
    inv_scaled = tf.inverse_affine(scaled)
    assert inv_scaled is not None and np.allclose(inv_scaled @ scaled, np.eye(4), atol=1e-12)
    assert tf.inverse_affine(tf.scale([1, 1, 0]) @ view) is None  # flattening: no pose


@pytest.mark.parametrize(("fov", "aspect", "near", "far"), [(45, 1.5, 0.1, 100), (90, 0.5, 2, 3)])
def test_perspective_round_trips(fov: float, aspect: float, near: float, far: float) -> None:
    cam = camera_of_projection(tf.perspective(fov, aspect, near, far))
    assert cam is not None and cam["type"] == "perspective"
    lens = cam["perspective"]
    assert lens["yfov"] == pytest.approx(math.radians(fov))
    assert lens["aspectRatio"] == pytest.approx(aspect)
    assert lens["znear"] == pytest.approx(near) and lens["zfar"] == pytest.approx(far)


def test_orthographic_round_trips_and_off_centre_is_none() -> None:
    cam = camera_of_projection(tf.orthographic(-2, 2, -1, 1, 0.5, 10))
    assert cam is not None and cam["type"] == "orthographic"
    assert cam["orthographic"] == pytest.approx({"xmag": 2, "ymag": 1, "znear": 0.5, "zfar": 10})
    assert camera_of_projection(tf.orthographic(-1, 3, -1, 1, 0.5, 10)) is None
    assert camera_of_projection(tf.frustum(-0.1, 0.3, -0.1, 0.1, 0.5, 20)) is None


def test_flip_maps_gl_texture_space_to_gltf() -> None:
    """F (s, t, 1) = (s, 1 − t, 1), its own inverse; F · A · F of a pure rotation keeps the
    angle's magnitude with glTF's v-down sense (R(−θ))."""
    st_ = np.array([0.25, 0.8, 1.0])
    assert np.allclose(FLIP @ st_, [0.25, 0.2, 1.0])
    assert np.allclose(FLIP @ FLIP, np.eye(3))
    a = tf.uv_transform(rotate_deg=30, center=(0, 0))
    g = FLIP @ a @ FLIP
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert np.allclose(g[:2, :2], [[c, s], [-s, c]])


def test_transform_keys_unwrap_rotation_and_skip_constants() -> None:
    mats = [
        tf.uv_transform(offset=(0.1 * k, 0), rotate_deg=170 * k, scaling=(2, 2)) for k in range(4)
    ]
    keys = transform_keys(tuple(mats))
    assert set(keys) == {"offset", "rotation"}  # scale 2 is constant: not keyed
    assert np.allclose(np.diff(keys["rotation"]), math.radians(170))  # no jump at ±π
    assert tf.trs_of(mats[0]) is not None


def test_fits_is_float32s_range() -> None:
    assert fits([0.0, -3.4e38, 1e-45]) and fits(np.zeros(0))
    assert not fits([3.5e38]) and not fits([float("nan")]) and not fits([float("inf")])
