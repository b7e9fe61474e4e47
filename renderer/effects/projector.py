"""Projective texturing (DESIGN §3, projector): ``(s, t, r, q) = B · P · L · M · p``, divided
by q per fragment (or per vertex: the affine artifact), masked by the shine-through fixes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from renderer import texgen
from renderer import transforms as tf
from renderer.constants import EPS_Q
from renderer.effects.base import (
    F64,
    DepthView,
    Effect,
    Fragment,
    GltfCarrier,
    GltfNode,
    Mask,
    Varying,
)
from renderer.env import Env, Surface
from renderer.sampling import Chains
from renderer.textures import Texture
from schemas.layers import ProjectorLayer
from schemas.quality import QualityKnobs


@dataclass(frozen=True)
class ProjectorOptions:
    backface: str  # normal | lighting | none
    projection: str  # perspective | orthographic
    depth_clip: bool
    divide: str  # fragment | vertex (the projective_divide knob)
    falloff: str = "none"  # none | linear | inverse_square
    soft: bool = False  # edge_softness > 0
    occlusion: str = "none"  # none | nearest | pcf3 | pcf5 (the depth map's filter)

    @property
    def taps(self) -> int:
        """The half-width of the depth map's filter: 0 (one tap), 1 (3 × 3) or 2 (5 × 5)."""
        return {"pcf3": 1, "pcf5": 2}.get(self.occlusion, 0)

    @property
    def face(self) -> bool:
        """Whether a facing term is computed (any shine-through fix)."""
        return self.backface != "none"

    @property
    def to_eye(self) -> bool:
        """Whether facing is measured towards the eye (else along the forward axis)."""
        return self.backface == "normal" and self.projection == "perspective"

    @property
    def view(self) -> bool:
        """Whether the projector's view matrix is a uniform (facing or distance need it)."""
        return self.to_eye or self.falloff != "none"


@dataclass(frozen=True)
class ProjectorFragment(Fragment):
    """A fragment that also knows how far inside the frustum's soft edge it is (1: inside)."""

    fade: F64 = field(default_factory=lambda: np.ones(0))


def projector_aspect(layer: ProjectorLayer, env: Env) -> float:
    """The frustum's width / height: ``aspect``, else the texture's."""
    tex = env.textures[layer.texture]
    return layer.aspect or tex.width / tex.height


def occluded(layer: ProjectorLayer, env: Env, centred: F64) -> Mask:
    """Whether the mesh hides each point (centred object space) from the projector: the
    segment to its eye, or for an orthographic one the ray towards it along −forward."""
    from renderer import raycast

    points = raycast.world_points(env, centred)
    eye = np.asarray(layer.eye, dtype=np.float64)
    if layer.projection == "orthographic":
        back = eye - np.asarray(layer.target, dtype=np.float64)
        return raycast.blocked(env, points, eye, direction=back / np.linalg.norm(back))
    return raycast.blocked(env, points, eye)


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
            falloff="none" if layer.falloff == "none" else layer.falloff.mode,
            soft=layer.edge_softness > 0,
            occlusion="none" if layer.occlusion == "none" else layer.occlusion.filter,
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
        if options.face:
            out = (*out, Varying("face", "float"))
        return (*out, Varying("dist", "float")) if options.falloff != "none" else out

    def view_dependent(self, layer: ProjectorLayer) -> bool:
        return False  # the projector's own pose and the model: the camera does not enter

    def uniforms(self, layer: ProjectorLayer, env: Env, t: float) -> dict[str, F64]:
        texmat, projview, projnormal = projector_matrices(layer, env)
        u = {"texture_matrix": texmat}
        if layer.backface != "none":
            u["projector_normal"] = projnormal
        if (layer.backface == "normal" and layer.projection == "perspective") or (
            layer.falloff != "none"
        ):
            u["projector_view"] = projview
        return u

    def pose(self, layer: ProjectorLayer, env: Env, t: float) -> F64:
        """B · P · L · M_c: the projector's frustum on the mesh (it does not move today)."""
        return projector_matrices(layer, env)[0]

    def sample_uniforms(self, layer: ProjectorLayer) -> dict[str, Any]:
        u: dict[str, Any] = {"border_color": np.array(layer.border_color)}
        if layer.falloff != "none":
            u["falloff_range"] = layer.falloff.range
        if layer.edge_softness > 0:
            u["edge_softness"] = layer.edge_softness
        if layer.occlusion != "none":
            u["depth_bias"] = layer.occlusion.bias
            if layer.occlusion.filter != "nearest":
                u["depth_texel"] = 1.0 / layer.occlusion.resolution
        return u

    def depth_view(self, layer: ProjectorLayer, env: Env) -> DepthView | None:
        """With ``occlusion: depth``: the mesh from the projector (its P · L · M_c, the
        texture matrix without the bias), slope-scaled by ``slope_bias``."""
        if layer.occlusion == "none":
            return None
        texmat, _, _ = projector_matrices(layer, env)
        clip = np.linalg.inv(tf.texture_bias()) @ texmat
        occ = layer.occlusion
        return DepthView(clip, occ.resolution, occ.slope_bias)

    def coords(
        self, layer: ProjectorLayer, env: Env, surface: Surface, t: float
    ) -> tuple[F64, Mask]:
        """``texgen.projector_coords``; with ``occlusion``, also not valid where the mesh lies
        between the point and the projector (ray cast in float64, DESIGN §13)."""
        stq, valid = self._unoccluded(layer, env, surface)
        if layer.occlusion != "none" and valid.any():
            valid = valid.copy()
            ask = np.flatnonzero(valid)  # rays only where nothing else masks the point
            valid[ask] = ~occluded(layer, env, surface.position[ask])
        return stq, valid

    def _unoccluded(self, layer: ProjectorLayer, env: Env, surface: Surface) -> tuple[F64, Mask]:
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

    def fragment(
        self, layer: ProjectorLayer, env: Env, surface: Surface, t: float
    ) -> ProjectorFragment:
        """Divided per sample; masked (border colour) where q ≤ ε or back-facing; the
        ``lighting`` fix scales by its Lambert term and ``falloff`` by its factor; the soft
        edge fades towards the border colour (``texels``)."""
        stq, ok = self.coords(layer, env, surface, t)
        # divided wherever q > ε, masked or not: a sample's neighbours (for the mip level)
        # may be masked or occluded and still need their (s, t)
        q = np.where(stq[:, 3] > EPS_Q, stq[:, 3], 1.0)
        st = stq[:, :2] / q[:, None]
        _, projview, projnormal = projector_matrices(layer, env)
        scale = np.ones(len(surface))
        if layer.backface == "lighting":
            scale = texgen.lambert(surface.normal, projnormal)
        if layer.falloff != "none":
            orthographic = layer.projection == "orthographic"
            d = texgen.projector_distance(surface.position_h, projview, orthographic=orthographic)
            scale = scale * texgen.falloff(d, layer.falloff.mode, layer.falloff.range)
        return ProjectorFragment(st, ok, scale, texgen.edge_fade(st, layer.edge_softness))

    def texels(
        self,
        layer: ProjectorLayer,
        texture: Texture,
        fragment: Fragment,
        beside: tuple[Fragment, Fragment] | None,
        chains: Chains,
    ) -> F64:
        """The 2D texels, mixed towards the border colour by the soft edge's fade."""
        texel = super().texels(layer, texture, fragment, beside, chains)
        if layer.edge_softness <= 0:
            return texel
        assert isinstance(fragment, ProjectorFragment)
        border = np.array(layer.border_color, dtype=np.float64)
        return np.asarray(border + (texel - border) * fragment.fade[:, None])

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
