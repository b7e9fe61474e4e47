"""Texture-matrix animation (DESIGN §3, matrix): ``(s', t') = K · src`` with K = A(t) composed
with the source selection, src the uv, the position or the normal (object or eye space)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer import texgen
from renderer import transforms as tf
from renderer.effects.base import F64, Effect, Mask, Varying
from renderer.env import Env, Surface
from schemas.layers import MatrixLayer
from schemas.quality import QualityKnobs

PERIOD = {"repeat": 1.0, "mirror": 2.0}


@dataclass(frozen=True)
class MatrixOptions:
    source: str  # uv | position_object | position_eye | normal_object | normal_eye

    @property
    def normal(self) -> bool:
        return self.source.startswith("normal")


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
        sel = env.modelview
    else:
        sel = np.eye(4)
    k = a[:2, :2] @ sel[:2, :]
    k[:, 3] += a[:2, 2]
    return k


def matrix_source(layer: MatrixLayer, env: Env, surface: Surface | None = None) -> F64:
    """The homogeneous source vector (n, 4) per point of ``surface`` (default: the
    vertices)."""
    s = surface or env.vertices
    n = len(s)
    if layer.source == "uv":
        assert s.uv is not None
        return np.column_stack([s.uv, np.zeros(n), np.ones(n)])
    if layer.source.startswith("position"):
        return s.position_h
    normals = s.normal
    if layer.source == "normal_eye":
        normals = normals @ env.normal_eye.T
    return texgen.homogeneous(texgen.safe_normalize(normals)[0])


class MatrixEffect(Effect[MatrixLayer, MatrixOptions]):
    schema = MatrixLayer
    components = ("s", "t")

    def options(self, layer: MatrixLayer, knobs: QualityKnobs) -> MatrixOptions:
        return MatrixOptions(source=layer.source)

    def inputs(self, options: MatrixOptions) -> tuple[Varying, ...]:
        return (Varying("src", "vec3"),)

    def outputs(self, options: MatrixOptions) -> tuple[Varying, ...]:
        return (Varying("st", "vec2"),)

    def view_dependent(self, layer: MatrixLayer) -> bool:
        return layer.source in ("position_eye", "normal_eye")

    def uniforms(self, layer: MatrixLayer, env: Env, t: float) -> dict[str, F64]:
        k4 = np.zeros((4, 4))
        k4[:2] = matrix_k(layer, env, t)
        u = {"coord_matrix": k4}
        if layer.source == "normal_eye":
            u["normal_eye"] = env.normal_eye
        return u

    def coords(self, layer: MatrixLayer, env: Env, surface: Surface, t: float) -> tuple[F64, Mask]:
        return texgen.matrix_coords(matrix_source(layer, env, surface), matrix_k(layer, env, t))


EFFECT = MatrixEffect()
