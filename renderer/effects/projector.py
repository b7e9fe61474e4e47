"""Projective texturing (DESIGN §3, projector): ``(s, t, r, q) = B · P · L · M · p``, divided
by q per fragment (or per vertex: the affine artifact), masked by the shine-through fixes."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from renderer import texgen
from renderer import transforms as tf
from renderer.effects.base import F64, Effect, Fragment, GltfCarrier, GltfNode, Mask, Varying
from renderer.env import Env, Surface
from schemas.layers import ProjectorLayer
from schemas.quality import QualityKnobs


@dataclass(frozen=True)
class ProjectorOptions:
    backface: str  # normal | lighting | none
    projection: str  # perspective | orthographic
    depth_clip: bool
    divide: str  # fragment | vertex (the projective_divide knob)

    @property
    def face(self) -> bool:
        """Whether a facing term is computed (any shine-through fix)."""
        return self.backface != "none"

    @property
    def to_eye(self) -> bool:
        """Whether facing is measured towards the eye (else along the forward axis)."""
        return self.backface == "normal" and self.projection == "perspective"


def projector_aspect(layer: ProjectorLayer, env: Env) -> float:
    """The frustum's width / height: ``aspect``, else the texture's."""
    tex = env.textures[layer.texture]
    return layer.aspect or tex.width / tex.height


def projector_matrices(layer: ProjectorLayer, env: Env) -> tuple[F64, F64, F64]:
    """(texmat = B·P·L·M_c, projview = L·M_c, projnormal = N(L·M))."""
    aspect = projector_aspect(layer, env)
    view = tf.look_at(layer.eye, layer.target, layer.up)
    if layer.projection == "perspective":
        proj = tf.perspective(layer.fov_y_deg, aspect, layer.near, layer.far)
    else:
        h = layer.height / 2
        proj = tf.orthographic(-h * aspect, h * aspect, -h, h, layer.near, layer.far)
    projview = view @ env.model_c
    return tf.texture_bias() @ proj @ projview, projview, tf.normal_matrix(view @ env.model)


class ProjectorEffect(Effect[ProjectorLayer, ProjectorOptions]):
    schema = ProjectorLayer
    components = ("s", "t", "r", "q")

    def options(self, layer: ProjectorLayer, knobs: QualityKnobs) -> ProjectorOptions:
        return ProjectorOptions(
            backface=layer.backface,
            projection=layer.projection,
            depth_clip=layer.depth_clip,
            divide=knobs.projective_divide,
        )

    def stage(self, options: ProjectorOptions, texgen_stage: str) -> str:
        # a per-vertex divide is per-vertex texgen, whatever the stage knob says
        return "vertex" if options.divide == "vertex" else texgen_stage

    def inputs(self, options: ProjectorOptions) -> tuple[Varying, ...]:
        normal = (Varying("n", "vec3"),) if options.face else ()
        return (Varying("p", "vec3"), *normal)

    def outputs(self, options: ProjectorOptions) -> tuple[Varying, ...]:
        out: tuple[Varying, ...] = (Varying("stq", "vec4"),)
        if options.divide == "vertex":
            out = (Varying("st", "vec2"), Varying("ok", "float"), Varying("rq", "float"))
        return (*out, Varying("face", "float")) if options.face else out

    def view_dependent(self, layer: ProjectorLayer) -> bool:
        return False  # the projector's own pose and the model: the camera does not enter

    def uniforms(self, layer: ProjectorLayer, env: Env, t: float) -> dict[str, F64]:
        texmat, projview, projnormal = projector_matrices(layer, env)
        u = {"texture_matrix": texmat}
        if layer.backface != "none":
            u["projector_normal"] = projnormal
        if layer.backface == "normal" and layer.projection == "perspective":
            u["projector_view"] = projview
        return u

    def sample_uniforms(self, layer: ProjectorLayer) -> dict[str, Any]:
        return {"border_color": np.array(layer.border_color)}

    def coords(
        self, layer: ProjectorLayer, env: Env, surface: Surface, t: float
    ) -> tuple[F64, Mask]:
        texmat, projview, projnormal = projector_matrices(layer, env)
        return texgen.projector_coords(
            surface.position_h,
            surface.normal,
            texmat,
            projview,
            projnormal,
            orthographic=layer.projection == "orthographic",
            backface=layer.backface,
            depth_clip=layer.depth_clip,
        )

    def fragment(self, layer: ProjectorLayer, env: Env, surface: Surface, t: float) -> Fragment:
        """Divided per sample; masked (border colour) where q ≤ ε or back-facing; the
        ``lighting`` fix scales by its Lambert term."""
        stq, ok = self.coords(layer, env, surface, t)
        q = np.where(ok, stq[:, 3], 1.0)
        st = stq[:, :2] / q[:, None]
        if layer.backface == "lighting":
            scale = texgen.lambert(surface.normal, projector_matrices(layer, env)[2])
        else:
            scale = np.ones(len(surface))
        return Fragment(st, ok, scale)

    def gltf(self, layer: ProjectorLayer, env: Env, coords: F64, times: list[float]) -> GltfCarrier:
        """The raw (s, t, r, q) per vertex (glTF cannot divide by q per fragment), and a node
        at the projector's pose with a camera of its frustum."""
        aspect = projector_aspect(layer, env)
        near, far = layer.near, layer.far
        if layer.projection == "perspective":
            yfov = math.radians(layer.fov_y_deg)
            lens = {"yfov": yfov, "aspectRatio": aspect, "znear": near, "zfar": far}
        else:
            h = layer.height / 2
            lens = {"xmag": h * aspect, "ymag": h, "znear": near, "zfar": far}
        camera = {"type": layer.projection, layer.projection: lens}
        pose = np.eye(4)  # the inverse of the projector's rigid view: R^T, and the eye
        pose[:3, :3] = tf.look_at(layer.eye, layer.target, layer.up)[:3, :3].T
        pose[:3, 3] = layer.eye
        frustum = {
            "projection": layer.projection, "fov_y_deg": layer.fov_y_deg,
            "height": layer.height, "aspect": aspect, "near": near, "far": far,
        }  # fmt: skip
        node = GltfNode(pose, camera, frustum)
        return GltfCarrier("attribute", uv=coords, attribute="STRQ", node=node)


EFFECT = ProjectorEffect()
