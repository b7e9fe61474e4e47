"""Effects: for each layer kind, what it reads, its shader signature, its float64 uniforms and
its per-vertex coordinates. Adding an effect is one schema class, one GLSL snippet pair and
one entry in ``EFFECTS``.

The uniforms and the numpy coordinates come from the same float64 matrices, composed here
once per frame; the GLSL snippets and ``renderer.texgen`` then apply them independently.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from renderer import texgen
from renderer import transforms as tf
from renderer.meshes import Mesh
from renderer.textures import Texture
from schemas.scene import (
    TRS,
    LookAtCamera,
    MatrixLayer,
    ProjectorLayer,
    Scene,
    SphereMapLayer,
)

F64 = NDArray[np.float64]
LayerSpec = MatrixLayer | ProjectorLayer | SphereMapLayer
PERIOD = {"repeat": 1.0, "mirror": 2.0}


@dataclass(frozen=True)
class Env:
    """What every layer's math needs: the mesh, and float64 matrices. ``model_c`` is the
    model matrix with the mesh centre folded in (it maps the centred, uploaded positions)."""

    mesh: Mesh
    model: F64
    model_c: F64
    view: F64
    proj: F64
    textures: dict[str, Texture]

    @cached_property
    def centred(self) -> F64:
        """The positions as uploaded (centred), computed once per job."""
        return self.mesh.positions - self.mesh.center

    @cached_property
    def centred_h(self) -> F64:
        """``centred`` with w = 1, (n, 4): made once for every layer that transforms it."""
        return texgen.homogeneous(self.centred)


def make_env(scene: Scene, mesh: Mesh, textures: dict[str, Texture]) -> Env:
    m = scene.model
    model = tf.trs(m.translate, m.rotate_deg, m.scale) if isinstance(m, TRS) else np.array(m)
    cam = scene.camera
    out = scene.output
    if isinstance(cam, LookAtCamera):
        view = tf.look_at(cam.eye, cam.target, cam.up)
        aspect = cam.aspect or out.width / out.height
        proj = tf.perspective(cam.fov_y_deg, aspect, cam.near, cam.far)
    else:
        view, proj = np.array(cam.view), np.array(cam.projection)
    model_c = model @ tf.translate(mesh.center)
    return Env(mesh, model, model_c, view, proj, textures)


# --------------------------------------------------------------------------- matrix


def uv_matrix(layer: MatrixLayer, t: float) -> F64:
    """A(t), its translation reduced in float64 under repeat/mirror addressing."""
    if layer.matrix is not None:
        base = np.array(layer.matrix, dtype=np.float64)
        anim = tf.uv_transform(
            offset=[s * t for s in layer.scroll_per_s],
            rotate_deg=layer.rotate_deg_per_s * t,
            center=layer.center,
        )
        a = anim @ base
    else:
        offset = [o + s * t for o, s in zip(layer.offset, layer.scroll_per_s, strict=True)]
        angle = layer.rotate_deg + layer.rotate_deg_per_s * t
        a = tf.uv_transform(
            offset=offset, rotate_deg=angle, scaling=layer.scale, center=layer.center
        )
    period = PERIOD.get(layer.address)
    return tf.reduce_translation(a, period) if period else a


def matrix_k(layer: MatrixLayer, env: Env, t: float) -> F64:
    """K (2, 4): (s', t') = K · src4, with src4 the homogeneous source vector the shader reads
    (uv as (s, t, 0, 1); centred position; unit object or eye normal)."""
    a = uv_matrix(layer, t)
    if layer.source == "position_object":
        sel = tf.translate(env.mesh.center)
    elif layer.source == "position_eye":
        sel = env.view @ env.model_c
    else:
        sel = np.eye(4)
    k = a[:2, :2] @ sel[:2, :]
    k[:, 3] += a[:2, 2]
    return k


def matrix_source(layer: MatrixLayer, env: Env) -> F64:
    mesh = env.mesh
    n = len(mesh.positions)
    if layer.source == "uv":
        assert mesh.uvs is not None
        return np.column_stack([mesh.uvs, np.zeros(n), np.ones(n)])
    if layer.source.startswith("position"):
        return env.centred_h
    normals = mesh.normals
    if layer.source == "normal_eye":
        normals = normals @ tf.normal_matrix(env.view @ env.model).T
    return texgen.homogeneous(texgen.safe_normalize(normals)[0])


def matrix_uniforms(layer: MatrixLayer, env: Env, t: float) -> dict[str, F64]:
    k4 = np.zeros((4, 4))
    k4[:2] = matrix_k(layer, env, t)
    u = {"u_k": k4}
    if layer.source == "normal_eye":
        u["u_ne"] = tf.normal_matrix(env.view @ env.model)
    return u


def matrix_coords(layer: MatrixLayer, env: Env, t: float) -> tuple[F64, NDArray[np.bool_]]:
    return texgen.matrix_coords(matrix_source(layer, env), matrix_k(layer, env, t))


# --------------------------------------------------------------------------- projector


def projector_matrices(layer: ProjectorLayer, env: Env) -> tuple[F64, F64, F64]:
    """(texmat = B·P·L·M_c, projview = L·M_c, projnormal = N(L·M))."""
    tex = env.textures[layer.texture]
    aspect = layer.aspect or tex.width / tex.height
    view = tf.look_at(layer.eye, layer.target, layer.up)
    if layer.projection == "perspective":
        proj = tf.perspective(layer.fov_y_deg, aspect, layer.near, layer.far)
    else:
        h = layer.height / 2
        proj = tf.orthographic(-h * aspect, h * aspect, -h, h, layer.near, layer.far)
    projview = view @ env.model_c
    return tf.texture_bias() @ proj @ projview, projview, tf.normal_matrix(view @ env.model)


def projector_uniforms(layer: ProjectorLayer, env: Env, t: float) -> dict[str, F64]:
    texmat, projview, projnormal = projector_matrices(layer, env)
    u = {"u_tm": texmat, "u_border": np.array(layer.border_color)}
    if layer.backface != "none":
        u["u_pn"] = projnormal
    if layer.backface == "normal" and layer.projection == "perspective":
        u["u_pv"] = projview
    return u


def projector_coords(layer: ProjectorLayer, env: Env, t: float) -> tuple[F64, NDArray[np.bool_]]:
    texmat, projview, projnormal = projector_matrices(layer, env)
    return texgen.projector_coords(
        env.centred_h,
        env.mesh.normals,
        texmat,
        projview,
        projnormal,
        orthographic=layer.projection == "orthographic",
        backface=layer.backface,
        depth_clip=layer.depth_clip,
    )


# --------------------------------------------------------------------------- sphere map


def sphere_uniforms(layer: SphereMapLayer, env: Env, t: float) -> dict[str, F64]:
    u = {"u_ne": tf.normal_matrix(env.view @ env.model)}
    if layer.mode == "reflection":
        u["u_mv"] = env.view @ env.model_c
    return u


def sphere_coords(layer: SphereMapLayer, env: Env, t: float) -> tuple[F64, NDArray[np.bool_]]:
    return texgen.sphere_map_coords(
        env.centred_h,
        env.mesh.normals,
        env.view @ env.model_c,
        tf.normal_matrix(env.view @ env.model),
        mode=layer.mode,
    )


# --------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class Effect:
    snippet: str
    components: tuple[str, ...]
    reads: Callable[[Any], frozenset[str]]
    signature: Callable[[Any], tuple[Any, ...]]
    uniforms: Callable[[Any, Env, float], dict[str, F64]]
    coords: Callable[[Any, Env, float], tuple[F64, NDArray[np.bool_]]]


EFFECTS: dict[str, Effect] = {
    "matrix": Effect(
        "texmatrix",
        ("s", "t"),
        lambda lay: lay.reads(),
        lambda lay: (lay.source,),
        matrix_uniforms,
        matrix_coords,
    ),
    "projector": Effect(
        "projector",
        ("s", "t", "r", "q"),
        lambda lay: lay.reads(),
        lambda lay: (lay.backface, lay.projection, lay.depth_clip),
        projector_uniforms,
        projector_coords,
    ),
    "sphere_map": Effect(
        "spheremap",
        ("s", "t"),
        lambda lay: lay.reads(),
        lambda lay: (lay.mode,),
        sphere_uniforms,
        sphere_coords,
    ),
}


def effect_of(layer: LayerSpec) -> Effect:
    return EFFECTS[layer.effect]


def attributes_read(layers: list[LayerSpec]) -> frozenset[str]:
    """Mesh attributes any layer reads (positions are always read)."""
    out = {"position"}
    for layer in layers:
        out |= effect_of(layer).reads(layer)
    return frozenset(out)


def mvp(env: Env) -> F64:
    return env.proj @ env.view @ env.model_c
