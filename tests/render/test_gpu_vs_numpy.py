"""The GPU's per-vertex coordinates (transform feedback) against the float64 reference.

Bound (float32, round-to-nearest, unit roundoff u = 2⁻²⁴): a coordinate computed as a dot
product of a float32-rounded matrix row and a float32-rounded input vector of length 4 has an
error below ~(4 + 2)·u·Σ|K_ij·x_j| (rounding of both operands, then 3 additions); we allow
16·u·Σ|K_ij·x_j| (+ 1e-6 absolute for the normalisations). The sphere map's reflection form
divides by m, so its error grows as 1/m: 64·u·(1 + 2/m). Validity flags are compared where the
deciding quantity (q − ε, the facing term) is farther from its threshold than its own bound.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from renderer import texgen
from renderer import transforms as tf
from renderer.constants import EPS_Q
from renderer.effects.matrix import matrix_k, matrix_source
from renderer.effects.projector import projector_matrices
from tests.conftest import asset_mesh, asset_texture
from tests.helpers import gl_job

U32 = 2.0**-24
MESHES = ["spot", "stanford-bunny", "teapot", "suzanne"]


def base_scene(assets: Path, mesh: str, layers: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "mesh": asset_mesh(assets, mesh),
        "textures": {"t": asset_texture(assets, "spot_texture.png")},
        "layers": layers,
        "output": {"width": 32, "height": 32},
    }


def dot_bound(k: np.ndarray, x: np.ndarray) -> np.ndarray:
    return 16 * U32 * (np.abs(x) @ np.abs(k).T) + 1e-6


@pytest.mark.gl
@pytest.mark.assets
@pytest.mark.parametrize("mesh", MESHES)
def test_matrix_layer(assets: Path, mesh: str) -> None:
    source = "uv" if mesh == "spot" else "position_eye"
    layer = {
        "effect": "matrix",
        "texture": "t",
        "source": source,
        "scroll_per_s": [0.3, -0.2],
        "rotate_deg_per_s": 17,
        "scale": [3, 2],
    }
    with gl_job(base_scene(assets, mesh, [layer])) as (job, inputs, scene):
        t = 12.5
        got = job.capture(t)["v_st0"].astype(np.float64)
        lay = scene.layers[0]
        want, _ = texgen.matrix_coords(matrix_source(lay, inputs.env), matrix_k(lay, inputs.env, t))
        bound = dot_bound(matrix_k(lay, inputs.env, t), matrix_source(lay, inputs.env))
        assert (np.abs(got - want) <= bound).all(), np.abs(got - want).max()


@pytest.mark.gl
@pytest.mark.assets
@pytest.mark.parametrize("mesh", MESHES)
@pytest.mark.parametrize("backface", ["normal", "lighting", "none"])
def test_projector_layer(assets: Path, mesh: str, backface: str) -> None:
    layer = {
        "effect": "projector",
        "texture": "t",
        "eye": [0.4, 1.5, 2.5],
        "target": [0, 0, 0],
        "fov_y_deg": 40,
        "backface": backface,
    }
    doc = base_scene(assets, mesh, [layer])
    with gl_job(doc) as (job, inputs, scene):
        out = job.capture(0.0)
        lay = scene.layers[0]
        texmat, projview, projnormal = projector_matrices(lay, inputs.env)
        x = texgen.homogeneous(inputs.env.centred)
        want, valid = texgen.projector_coords(
            inputs.env.centred,
            inputs.mesh.normals,
            texmat,
            projview,
            projnormal,
            orthographic=False,
            backface=backface,
            depth_clip=False,
        )
        got = out["v_stq0"].astype(np.float64)
        bound = dot_bound(texmat, x)
        assert (np.abs(got - want) <= bound).all(), np.abs(got - want).max()
        q_clear = np.abs(want[:, 3] - EPS_Q) > bound[:, 3]
        gpu_valid = got[:, 3] > EPS_Q
        if backface != "none":
            face = out["v_face0"][:, 0].astype(np.float64)
            gpu_valid &= face > 0
            q_clear &= np.abs(face) > 1e-5
        assert (gpu_valid == valid)[q_clear].all()


@pytest.mark.gl
@pytest.mark.assets
@pytest.mark.parametrize("mesh", MESHES)
@pytest.mark.parametrize("mode", ["normal", "reflection"])
def test_sphere_map_layer(assets: Path, mesh: str, mode: str) -> None:
    layer = {"effect": "sphere_map", "texture": "t", "mode": mode}
    doc = base_scene(assets, mesh, [layer])
    doc["model"] = {"rotate_deg": [20, 35, 0], "scale": [1, 1.5, 0.7]}
    with gl_job(doc) as (job, inputs, _scene):
        out = job.capture(0.0)
        env = inputs.env
        want, valid = texgen.sphere_map_coords(
            env.centred,
            inputs.mesh.normals,
            env.view @ env.model_c,
            tf.normal_matrix(env.view @ env.model),
            mode=mode,
        )
        got = out["v_st0"].astype(np.float64)
        if mode == "normal":
            bound = np.full(len(got), 1e-6)
        else:
            n, _ = texgen.safe_normalize(
                inputs.mesh.normals @ tf.normal_matrix(env.view @ env.model).T
            )
            u, _ = texgen.safe_normalize(texgen.apply(env.view @ env.model_c, env.centred)[:, :3])
            r = u - 2 * n * np.einsum("ij,ij->i", n, u)[:, None]
            m = 2 * np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2 + (r[:, 2] + 1) ** 2)
            bound = 64 * U32 * (1 + 2 / np.maximum(m, 1e-12)) + 1e-6
        err = np.abs(got - want).max(axis=1)
        assert (err <= bound).all(), (err / bound).max()
        assert (out["v_valid0"][:, 0] > 0.5)[valid].all()
