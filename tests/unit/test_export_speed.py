"""The coordinate export's fast paths give the same bits (DESIGN §17/§22: within 2× the numpy
floor, results identical): ``texgen.norm`` is ``np.linalg.norm``, ``safe_normalize`` is the
division it replaced, the builtin meshes keep their bytes, and the export computes with one
BLAS thread (the products are
memory-bound; spinning OpenBLAS threads on busy cores cost 2–3×)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from renderer import export, texgen
from renderer.export import coords
from renderer.inputs import load_inputs
from renderer.meshes import builtin_mesh, unit_normals
from schemas import parse_scene
from schemas.mesh import BuiltinMesh

HARD = np.array(
    [[0.0, 0.0, 0.0], [1e-300, 0.0, 0.0], [1e300, 1e300, 0.0], [np.inf, 0.0, 1.0],
     [np.nan, 1.0, 0.0], [-0.0, -1.0, 1e-12], [3.0, 4.0, 12.0], [1e-7, 1e-7, 1e-7]]
)  # fmt: skip


def vectors(columns: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    v = rng.normal(size=(20000, columns)) * 10.0 ** rng.uniform(-9, 9, size=(20000, 1))
    hard = np.column_stack([HARD, HARD[:, :1]]) if columns == 4 else HARD[:, :columns]
    return np.concatenate([v, hard])


def old_safe_normalize(v: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = length[..., 0] > eps
    return np.divide(v, length, out=np.zeros_like(v), where=ok[..., None]), ok


@pytest.mark.parametrize("columns", [2, 3, 4])
def test_norm_is_numpys_bit_for_bit(columns: int) -> None:
    v = vectors(columns)
    with np.errstate(over="ignore", invalid="ignore"):
        assert np.array_equal(texgen.norm(v), np.linalg.norm(v, axis=-1), equal_nan=True)


@pytest.mark.parametrize(("columns", "eps"), [(3, 1e-12), (2, 1e-15)])
def test_safe_normalize_is_the_old_division(columns: int, eps: float) -> None:
    v = vectors(columns)
    with np.errstate(over="ignore", invalid="ignore"):
        new, ok = texgen.safe_normalize(v, eps)
        old, old_ok = old_safe_normalize(v, eps)
    assert np.array_equal(ok, old_ok)
    assert np.array_equal(new, old, equal_nan=True)


SCENE = {
    "mesh": {"builtin": "sphere", "subdivisions": 24},
    "textures": {"t": {"builtin": "checker", "size": 8}},
    "layers": [
        {"effect": "matrix", "texture": "t", "scroll_per_s": [0.1, 0]},
        {"effect": "projector", "texture": "t", "eye": [2, 2, 2], "target": [0, 0, 0]},
        {"effect": "sphere_map", "texture": "t", "mode": "reflection"},
    ],
}


def test_the_export_computes_with_one_blas_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = parse_scene(SCENE)
    inputs = load_inputs(scene)
    seen: list[int] = []
    real = texgen.apply

    def apply(m: Any, p: Any) -> Any:
        seen.extend(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")
        return real(m, p)

    monkeypatch.setattr(texgen, "apply", apply)
    export.compute(list(scene.layers), inputs.env, scene.times(), "f64")
    assert seen and set(seen) == {coords.BLAS_THREADS}


def test_one_blas_thread_gives_the_same_coordinates(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = parse_scene(SCENE)
    inputs = load_inputs(scene)
    one = export.compute(list(scene.layers), inputs.env, scene.times(), "f64")
    monkeypatch.setattr(coords, "BLAS_THREADS", None)  # None: the library's own count
    many = export.compute(list(scene.layers), inputs.env, scene.times(), "f64")
    for a, b in zip(one, many, strict=True):
        assert np.array_equal(a.coords, b.coords) and np.array_equal(a.valid, b.valid)


# The code before the fast paths (at 9417b3d^), kept here as the reference: the fast paths
# must write its bytes — the bytes of every mesh, hence every result key. Compared live, on
# this machine's numpy: a recorded digest held only where the machine's SIMD trigonometry
# matched the one that recorded it (an AVX2 machine's sin/cos differ from an AVX-512 one's).


def _old_unit_normals(normals: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    out: np.ndarray = np.where(length > 0, normals / np.where(length > 0, length, 1.0), 0.0)
    return out


def _old_grid(nu: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1))
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv))
    a = (j * (nu + 1) + i).ravel()
    b, c, d = a + 1, a + nu + 1, a + nu + 2
    tris = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.int32)
    return uv, tris


def _old_rot(axis: int, deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = round(math.cos(a)), round(math.sin(a))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def _old_builtin(kind: str, s: int) -> tuple[np.ndarray, ...]:
    """(positions, normals, uvs, indices) as the old builtin_mesh wrote them."""
    if kind in ("sphere", "torus"):
        uv, tris = _old_grid(8 * s, 4 * s)
        phi = 2 * math.pi * uv[:, 0]
        if kind == "sphere":
            theta = math.pi * uv[:, 1]
            n = np.stack(
                [np.sin(theta) * np.sin(phi), -np.cos(theta), np.sin(theta) * np.cos(phi)], 1
            )
            pos = n.copy()
        else:
            theta = 2 * math.pi * uv[:, 1] - math.pi
            ring = np.stack([np.sin(phi), np.zeros_like(phi), np.cos(phi)], 1)
            n = ring * -np.cos(theta)[:, None] + np.array([0, 1.0, 0]) * -np.sin(theta)[:, None]
            pos = ring * 1.0 + 0.35 * n
        return pos, _old_unit_normals(n), uv, tris
    uv, tris = _old_grid(s, s)
    flat = np.concatenate([uv * 2 - 1, np.zeros((len(uv), 1))], 1)
    if kind == "plane":
        return flat, np.tile([0.0, 0.0, 1.0], (len(uv), 1)), uv, tris
    rots = [
        np.eye(3), _old_rot(1, 90), _old_rot(1, 180), _old_rot(1, 270), _old_rot(0, -90),
        _old_rot(0, 90),
    ]  # fmt: skip
    return (
        np.concatenate([(flat + np.array([0, 0, 1.0])) @ r.T for r in rots]),
        np.concatenate([np.tile(r @ [0, 0, 1.0], (len(uv), 1)) for r in rots]),
        np.concatenate([uv] * 6),
        np.concatenate([tris + k * len(uv) for k in range(6)]).astype(np.int32),
    )


def test_builtin_meshes_keep_their_bytes() -> None:
    for kind in ("sphere", "torus", "plane", "cube"):
        for s in (1, 2, 7, 40):
            m = builtin_mesh(BuiltinMesh(builtin=kind, subdivisions=s))
            got = (m.positions, m.normals, m.uvs, m.indices)
            for name, a, b in zip("pnui", got, _old_builtin(kind, s), strict=True):
                assert a is not None
                assert a.dtype == b.dtype and a.shape == b.shape, (kind, s, name)
                assert a.tobytes() == b.tobytes(), (kind, s, name)
    rng = np.random.default_rng(3)
    v = rng.normal(size=(5000, 3)) * 10.0 ** rng.uniform(-150, 150, size=(5000, 1))
    v[::7] = 0.0
    with np.errstate(all="ignore"):
        assert unit_normals(v).tobytes() == _old_unit_normals(v).tobytes()
