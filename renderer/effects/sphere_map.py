"""Sphere-map reflection (DESIGN §3, sphere_map): from the eye-space normal (``normal``) or
OpenGL's GL_SPHERE_MAP (``reflection``), falling back to the rim where m < ε_m."""

from __future__ import annotations

from dataclasses import dataclass

from renderer import texgen
from renderer.effects.base import F64, Effect, GltfCarrier, Mask, Varying
from renderer.env import Env, Surface
from schemas.layers import SphereMapLayer
from schemas.quality import QualityKnobs


@dataclass(frozen=True)
class SphereMapOptions:
    mode: str  # normal | reflection

    @property
    def reflection(self) -> bool:
        return self.mode == "reflection"


class SphereMapEffect(Effect[SphereMapLayer, SphereMapOptions]):
    schema = SphereMapLayer
    components = ("s", "t")

    def options(self, layer: SphereMapLayer, knobs: QualityKnobs) -> SphereMapOptions:
        return SphereMapOptions(mode=layer.mode)

    def inputs(self, options: SphereMapOptions) -> tuple[Varying, ...]:
        position = (Varying("p", "vec3"),) if options.reflection else ()
        return (Varying("n", "vec3"), *position)

    def outputs(self, options: SphereMapOptions) -> tuple[Varying, ...]:
        return (Varying("st", "vec2"), Varying("valid", "float"))

    def uniforms(self, layer: SphereMapLayer, env: Env, t: float) -> dict[str, F64]:
        u = {"normal_eye": env.normal_eye}
        if layer.mode == "reflection":
            u["modelview"] = env.modelview
        return u

    def coords(
        self, layer: SphereMapLayer, env: Env, surface: Surface, t: float
    ) -> tuple[F64, Mask]:
        return texgen.sphere_map_coords(
            surface.position_h, surface.normal, env.modelview, env.normal_eye, mode=layer.mode
        )

    def gltf(self, layer: SphereMapLayer, env: Env, coords: F64, times: list[float]) -> GltfCarrier:
        """A baked uv set: the sphere map's (s, t) per vertex for frame 0's camera (a viewer
        that moves the camera keeps them; they are right only from that view)."""
        note = "baked per vertex for frame 0's camera (sphere maps depend on the view)"
        return GltfCarrier("uv", uv=coords, note=note)


EFFECT = SphereMapEffect()
