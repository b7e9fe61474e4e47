"""The coordinate export's fast paths give the same bits (DESIGN §17/§22: within 2× the numpy
floor, results identical): ``texgen.norm`` is ``np.linalg.norm``, ``safe_normalize`` is the
division it replaced, the builtin meshes keep their bytes, and the export computes with one
BLAS thread (the products are
memory-bound; spinning OpenBLAS threads on busy cores cost 2–3×)."""

from __future__ import annotations

import hashlib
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


# the digest of the builtin meshes and of unit_normals on random vectors as the code before
# the fast paths (at de4f7bf) wrote them: the bytes of every mesh, hence every result key
BUILTIN_DIGEST = "40ffd82fee2e281c4fe196383667079010cd2fb28d4b1a4dbd4a991c7f339a9f"


def test_builtin_meshes_keep_their_bytes() -> None:
    h = hashlib.sha256()
    for kind in ("sphere", "torus", "plane", "cube"):
        for s in (1, 2, 7, 40):
            m = builtin_mesh(BuiltinMesh(builtin=kind, subdivisions=s))
            for a in (m.positions, m.normals, m.uvs, m.indices):
                assert a is not None
                h.update(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    rng = np.random.default_rng(3)
    v = rng.normal(size=(5000, 3)) * 10.0 ** rng.uniform(-150, 150, size=(5000, 1))
    v[::7] = 0.0
    with np.errstate(all="ignore"):
        h.update(unit_normals(v).tobytes())
    assert h.hexdigest() == BUILTIN_DIGEST
