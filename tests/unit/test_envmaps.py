"""Environment-map layouts in float64 (renderer/envmaps.py, DESIGN §12): the lookups against
the formulas as DESIGN writes them, their inverses, conversions, texel areas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from renderer import envmaps

RNG = np.random.default_rng(7)
DIRS = envmaps.unit(RNG.normal(size=(20000, 3)))
# the hard directions: cube edges and corners, the paraboloid's rim (z = 0), the equirect's
# poles and its wrap (x = 0, z > 0)
S = 1 / math.sqrt(2)
T = 1 / math.sqrt(3)
HARD = np.array(
    [
        [S, S, 0], [S, 0, S], [0, S, -S], [-S, -S, 0],
        [T, T, T], [-T, T, -T], [T, -T, T], [-T, -T, -T],
        [1, 0, 0], [0, 0, 1], [0, 0, -1], [0, 1, 0], [0, -1, 0],
        [0.6, 0.8, 0], [-0.8, 0, 0], [0, 0.3, math.sqrt(1 - 0.09)],
        [1e-17, 0.5, math.sqrt(0.75)], [-1e-17, 0.5, math.sqrt(0.75)],
    ]
)  # fmt: skip


def test_equirect_is_the_design_formula() -> None:
    st = envmaps.equirect_st(DIRS)
    x, y, z = DIRS.T
    assert np.allclose(st[:, 0], 0.5 + np.arctan2(x, -z) / (2 * math.pi), atol=0, rtol=0)
    assert np.allclose(st[:, 1], 0.5 + np.arcsin(y) / math.pi, atol=1e-15)
    # -Z is the centre, +X a quarter to the right, up is t = 1 (at the pole s = 0.5, as GL)
    assert np.allclose(envmaps.equirect_st(np.array([[0, 0, -1.0], [1, 0, 0], [0, 1, 0]])),
                       [[0.5, 0.5], [0.75, 0.5], [0.5, 1.0]])  # fmt: skip


@pytest.mark.parametrize(
    ("d", "face", "st"),
    [
        # GL 4.6 Table 8.19: (sc, tc, ma) per face, (s, t) = ((sc, tc)/|ma| + 1)/2
        ((1.0, 0.2, -0.4), 0, ((0.4 + 1) / 2, (-0.2 + 1) / 2)),
        ((-1.0, 0.2, -0.4), 1, ((-0.4 + 1) / 2, (-0.2 + 1) / 2)),
        ((0.3, 1.0, -0.5), 2, ((0.3 + 1) / 2, (-0.5 + 1) / 2)),
        ((0.3, -1.0, -0.5), 3, ((0.3 + 1) / 2, (0.5 + 1) / 2)),
        ((0.3, -0.6, 1.0), 4, ((0.3 + 1) / 2, (0.6 + 1) / 2)),
        ((0.3, -0.6, -1.0), 5, ((-0.3 + 1) / 2, (0.6 + 1) / 2)),
    ],
)
def test_cube_faces_follow_table_8_19(
    d: tuple[float, ...], face: int, st: tuple[float, ...]
) -> None:
    v = envmaps.unit(np.array([d]))
    got, f = envmaps.cube_st(v)
    assert int(f[0]) == face
    assert np.allclose(got[0], st, atol=1e-15)


def test_paraboloid_is_the_design_formula() -> None:
    st, half = envmaps.paraboloid_st(DIRS)
    x, y, z = DIRS.T
    front = z >= 0
    assert (half == np.where(front, 0, 1)).all()
    assert np.allclose(st[front, 0], 0.5 + 0.5 * x[front] / (1 + z[front]), atol=1e-15)
    assert np.allclose(st[~front, 0], 0.5 - 0.5 * x[~front] / (1 - z[~front]), atol=1e-15)
    assert np.allclose(st[:, 1], 0.5 + 0.5 * y / (1 + np.abs(z)), atol=1e-15)
    # z = 0 is on the rim of the front half
    rim, h = envmaps.paraboloid_st(np.array([[0.6, 0.8, 0.0]]))
    assert int(h[0]) == 0 and math.isclose(float(np.hypot(*(2 * rim[0] - 1))), 1.0)


@pytest.mark.parametrize("layout", ["equirect", "cube", "dual_paraboloid", "sphere"])
def test_each_lookup_inverts(layout: str) -> None:
    d = np.concatenate([DIRS, envmaps.unit(HARD)])
    if layout == "sphere":
        d = d[d[:, 2] > -0.999]  # the sphere map's one singular direction, −Z
    st, face = envmaps.lookup(layout, d)
    assert np.isfinite(st).all()
    if layout == "equirect":
        back = envmaps.equirect_dir(st[:, 0], st[:, 1])
    elif layout == "cube":
        back = envmaps.cube_dir(face, st[:, 0], st[:, 1])
    elif layout == "dual_paraboloid":
        back = envmaps.paraboloid_dir(face, st[:, 0], st[:, 1])
    else:
        back = envmaps.texel_dirs("sphere", (1, 1, 1), st[:, 0], st[:, 1])
    tol = 2e-7 if layout == "sphere" else 1e-12  # the sphere map's inverse squares a root
    assert np.abs(back - d).max() < tol


def test_hard_directions_are_finite_and_in_range() -> None:
    for layout in envmaps.LAYOUTS:
        st, _ = envmaps.lookup(layout, envmaps.unit(HARD))
        assert np.isfinite(st).all(), layout
        assert (st >= -1e-12).all() and (st <= 1 + 1e-12).all(), layout
    # the -Z singularity of the sphere map goes to the rim, finite
    assert np.isfinite(envmaps.sphere_st(np.array([[0.0, 0.0, -1.0]]))).all()
    # a zero direction is never NaN
    assert np.isfinite(envmaps.unit(np.zeros((3, 3)))).all()


def test_rotation_turns_counter_clockwise_seen_from_above() -> None:
    # θ = 90°: what the environment holds at +X is seen looking along world −Z
    r = envmaps.rotate_y(90.0)
    assert np.allclose(r @ [0, 0, -1.0], [1, 0, 0], atol=1e-15)
    assert np.allclose(envmaps.rotate_y(1e300), envmaps.rotate_y(math.fmod(1e300, 360)))
    assert np.isfinite(envmaps.rotate_y(-1e308)).all()


def smooth(d: np.ndarray) -> np.ndarray:
    """A smooth environment: RGB from the direction, and a band that varies with it."""
    rgb = 0.5 + 0.4 * d
    a = 0.6 + 0.3 * np.sin(2 * d[..., 0]) * np.cos(d[..., 1])
    return np.concatenate([rgb, a[..., None]], axis=-1)


def analytic(layout: str, size: int) -> np.ndarray:
    shape = envmaps.layout_shape(layout, size)
    _, h, w = shape
    gy, gx = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
    if layout == "cube":
        return np.stack([smooth(envmaps.cube_dir(f, gx / w, gy / h)) for f in range(6)])
    return smooth(envmaps.texel_dirs(layout, shape, gx, gy))


@pytest.mark.parametrize("src", ["equirect", "cube", "dual_paraboloid"])
@pytest.mark.parametrize("dst", ["equirect", "cube", "dual_paraboloid", "sphere"])
def test_conversions_match_the_function_they_sample(src: str, dst: str) -> None:
    """A map of a smooth environment converted to another layout holds that environment:
    within 2e-3 at every texel (bilinear on 64-texel maps of a function of slope ≤ 0.6), 8e-3
    from a paraboloid map (its rim texels cover 4× the centre's solid angle). A sphere map's
    outer ring (radius > 0.9) squeezes the back hemisphere and is not held to it."""
    got = envmaps.convert(analytic(src, 64), src, dst, 32)
    want = analytic(dst, 32)
    assert got.shape == want.shape
    err = np.abs(got - want)
    if dst == "sphere":
        c = (np.arange(32) + 0.5) / 32 * 2 - 1
        err = err[np.hypot(c[None, :], c[:, None]) <= 0.9]
    assert err.max() < (8e-3 if src == "dual_paraboloid" else 2e-3)


@pytest.mark.parametrize("layout", ["cube", "dual_paraboloid"])
def test_round_trip_through_equirect(layout: str) -> None:
    start = analytic("equirect", 64)
    there = envmaps.convert(start, "equirect", layout, 64)
    back = envmaps.convert(there, layout, "equirect", 64)
    assert np.abs(back - start).max() < (8e-3 if layout == "dual_paraboloid" else 3e-3)


def test_shrinking_averages_the_area() -> None:
    """A fine checker shrunk to a small cube: area-averaged, each texel near the mean
    grey; one point per texel (no averaging) aliases to black and white."""
    pano = np.zeros((256, 512, 4))
    pano[..., 3] = 1
    yy, xx = np.meshgrid(np.arange(256), np.arange(512), indexing="ij")
    pano[..., :3] = ((xx + yy) % 2)[..., None]
    k = envmaps.supersampling(256 * 512, 6 * 8 * 8)
    assert k == 8
    avg = envmaps.convert(pano, "equirect", "cube", 8)
    point = envmaps.convert(pano, "equirect", "cube", 8, samples=1)
    assert abs(avg[..., 0].mean() - 0.5) < 0.02
    assert avg[..., 0].std() < point[..., 0].std() / 3


def test_solid_angles_cover_the_sphere() -> None:
    for layout in ("equirect", "cube"):
        total = np.nansum(envmaps.texel_solid_angles(layout, 32))
        assert math.isclose(total, 4 * math.pi, rel_tol=1e-9), layout
    # the cube's spread tends to 3√3 (corner texels against the face centre's)
    assert abs(envmaps.solid_angle_spread("cube", 256) - 3 * math.sqrt(3)) < 0.05
    # the equirect's grows with the height (pole rows); the paraboloid's tends to 4
    assert (
        envmaps.solid_angle_spread("equirect", 128)
        > 2 * envmaps.solid_angle_spread("equirect", 64) * 0.9
    )
    assert abs(envmaps.solid_angle_spread("dual_paraboloid", 256) - 4) < 0.1
