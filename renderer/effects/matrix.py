"""Texture-matrix animation (DESIGN §3, matrix): ``(s', t') = K · src`` with K = A(t) composed
with the source selection, src the uv, the position or the normal (object or eye space)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer import texgen
from renderer import transforms as tf
from renderer.effects.base import F64, Effect, GltfCarrier, Mask, Varying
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


def uv_parts(layer: MatrixLayer, t: float) -> tuple[F64, F64]:
    """A(t) = anim · base, unreduced: ``base`` the static matrix (``matrix``, or the one of
    ``offset``, ``rotate_deg``, ``scale`` about ``center``; always T·R·S then) and ``anim``
    the motion at ``t`` (the scroll, and the rotation about ``center``)."""
    if layer.matrix is not None:
        base = np.array(layer.matrix, dtype=np.float64)
        anim = tf.uv_transform(
            offset=[s * t for s in layer.scroll_per_s],
            rotate_deg=layer.rotate_deg_per_s * t,
            center=layer.center,
        )
        return anim, base
    offset = [o + s * t for o, s in zip(layer.offset, layer.scroll_per_s, strict=True)]
    angle = layer.rotate_deg + layer.rotate_deg_per_s * t
    a = tf.uv_transform(offset=offset, rotate_deg=angle, scaling=layer.scale, center=layer.center)
    return a, np.eye(3)


def uv_matrix(layer: MatrixLayer, t: float) -> F64:
    """A(t), its translation reduced in float64 under repeat/mirror addressing."""
    anim, base = uv_parts(layer, t)
    a = anim @ base if layer.matrix is not None else anim
    period = PERIOD.get(layer.address)
    return tf.reduce_translation(a, period) if period else a


def unwrapped(layer: MatrixLayer, matrices: list[F64]) -> tuple[F64, ...]:
    """Key matrices whose translations are shifted, all by one whole number of periods (which
    samples the same texels under repeat/mirror), so that the first is reduced like
    ``uv_matrix``'s and interpolating between keys follows the scroll."""
    period = PERIOD.get(layer.address)
    if not period or not matrices:
        return tuple(matrices)
    shift = np.floor(matrices[0][:2, 2] / period) * period
    out = []
    for m in matrices:
        m = m.copy()
        m[:2, 2] -= shift
        out.append(m)
    return tuple(out)


def source_selection(layer: MatrixLayer, env: Env) -> F64:
    """The 4×4 whose first two rows take the homogeneous source vector to the (s, t) that
    A(t) transforms: the uncentred object position, the eye position, or the vector as is."""
    if layer.source == "position_object":
        return tf.translate(env.mesh.center)
    if layer.source == "position_eye":
        return env.modelview
    return np.eye(4)


def matrix_k(layer: MatrixLayer, env: Env, t: float) -> F64:
    """K (2, 4): (s', t') = K · src4, with src4 the homogeneous source vector the shader reads
    (uv as (s, t, 0, 1); centred position; unit object or eye normal)."""
    a = uv_matrix(layer, t)
    sel = source_selection(layer, env)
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

    def gltf(self, layer: MatrixLayer, env: Env, coords: F64, times: list[float]) -> GltfCarrier:
        """The source (s, t) as a uv set — the mesh's uvs themselves for ``source: uv``, else
        the selected position or normal components for frame 0's view, baked — and A(t) as
        its texture transform. A ``matrix`` with shear (which T·R·S cannot hold) is baked
        into the set; its motion stays a transform."""
        keys = times if layer.animated() and len(times) > 1 else times[:1]
        parts = [uv_parts(layer, t) for t in keys]
        src = matrix_source(layer, env)
        uv = None if layer.source == "uv" else src @ source_selection(layer, env)[:2, :].T
        note = None
        if layer.matrix is None or tf.trs_of(np.array(layer.matrix)) is not None:
            matrices = [anim @ base for anim, base in parts]
        else:
            base = parts[0][1]
            s = src[:, :2] if uv is None else uv
            uv = s @ base[:2, :2].T + base[:2, 2]
            matrices = [anim for anim, _ in parts] if layer.animated() else []
            note = "its matrix has shear, which KHR_texture_transform cannot hold: baked"
        if layer.source != "uv" and note is None:
            note = "the source components baked per vertex" + (
                " for frame 0's camera" if self.view_dependent(layer) else ""
            )
        return GltfCarrier("uv", uv=uv, transforms=unwrapped(layer, matrices), note=note)


EFFECT = MatrixEffect()
