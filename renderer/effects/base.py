"""What an effect is: everything one layer kind knows, in one object (DESIGN §10).

An effect declares, with named options (a frozen dataclass, never a positional tuple):

- ``schema``: its layer model (``schemas/layers/<effect>.py``); its name is that model's
  ``effect`` value;
- ``components``: the names of the coordinates it exports per vertex;
- ``options(layer, knobs)``: what changes its shader code (hashable; part of the program's
  signature), and ``stage(options, texgen_stage)``: where its texgen runs;
- ``inputs(options)`` and ``outputs(options)``: its varyings. The inputs are computed from
  the mesh attributes in the vertex stage; the outputs by its texgen function. Where texgen
  runs per vertex the outputs are the varyings, otherwise the inputs are; the base templates
  declare them in both shaders and the capture records them, from this one declaration;
- ``uniforms(layer, env, t)``: float64 uniforms of its texgen, per frame, and
  ``sample_uniforms(layer)``: those of its fragment sampling;
- ``coords(layer, env, surface, t)``: float64 coordinates and validity per point, and
  ``fragment(...)``: what the reference renderer samples with per pixel;
- ``texels(layer, texture, fragment, beside, chains)``: the reference renderer's float64
  filtered texels (default: a 2D texture at ``fragment.st`` with the layer's filter and
  address, its mip level from a footprint that ``periodic(layer)`` axes take the short way
  round), ``sampler(options)`` the GLSL sampler type and ``address(layer)`` the GL address
  mode per axis (s, t);
- ``export_parts``: how its components split into the npz's arrays (default: one,
  ``layer{i}``);
- ``gltf(layer, env, coords, times)``: how the layer travels in a glb (DESIGN §15): a uv set
  glTF samples (with its texture transform at each key time), or a raw attribute.

GLSL: ``glsl/effects/<name>.vert.glsl`` (``inputs{i}(out …)``, from the attributes),
``<name>.fn.glsl`` (``texgen{i}(inputs…, out outputs…)``), ``<name>.frag.glsl``
(``sample{i}(outputs…, inout uint mask)``); parameters in the order declared here.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, Literal, TypeVar

import numpy as np
from numpy.typing import NDArray

from renderer.env import Env, Surface
from renderer.sampling import Chains, footprint, mip_chain, sample
from renderer.textures import Texture
from schemas.layers import LayerBase, effect_name
from schemas.quality import QualityKnobs

F64 = NDArray[np.float64]
Mask = NDArray[np.bool_]
L = TypeVar("L", bound=LayerBase)
O = TypeVar("O")

FLOATS = {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4}


@dataclass(frozen=True)
class Varying:
    """A value passed between the stages: ``name`` (the GLSL parameter; the varying of layer
    i is ``v_{name}{i}``) and its GLSL type."""

    name: str
    type: str

    @property
    def floats(self) -> int:
        return FLOATS[self.type]


@dataclass(frozen=True)
class Fragment:
    """Per sample: the (s, t) a layer samples, where it applies (elsewhere: its border
    colour), and a scale of the sampled colour (1, or a lighting term)."""

    st: F64
    applies: Mask
    scale: F64


@dataclass(frozen=True)
class DepthView:
    """A depth pass a layer asks for (compiled and run only then, DESIGN §6): the mesh seen
    through ``clip`` (4×4, centred object → clip space) rendered once per job into a
    ``resolution``² depth texture with glPolygonOffset(``slope``, 0); the layer's fragment
    program reads it as ``u_depth{i}``."""

    clip: F64
    resolution: int
    slope: float


@dataclass(frozen=True)
class GltfNode:
    """A node a layer adds to a glb: its world ``pose`` (4×4, looking down its −Z), a glTF
    ``camera`` object (``{"type": …, "perspective" | "orthographic": {…}}``: a projector's
    frustum) and what ``extras.texgen`` says of it."""

    pose: F64
    camera: dict[str, Any]
    extras: dict[str, Any]


@dataclass(frozen=True)
class GltfCarrier:
    """How one layer travels in a glb (``renderer/export/glb/``, DESIGN §15).

    ``kind`` ``"uv"``: a 2-component set that glTF samples the layer's texture with — the
    mesh's own uvs (``uv`` None: TEXCOORD_0) or ``uv`` (n, 2), baked per vertex, GL
    orientation (t up; the writer flips it) — and ``transforms``, the 3×3 GL-convention uv
    matrix applied to that set at each key time (empty: none; one: static; else one per frame
    time, translations unwrapped so interpolating between keys follows the motion), written
    as KHR_texture_transform (+ KHR_animation_pointer). ``kind`` ``"attribute"``: coordinates
    glTF cannot sample, ``uv`` (n, C) written as the application-specific attribute
    ``_TEXGEN_<attribute>_<i>``. ``note``: why, where the layer travels otherwise than its
    effect's natural way. ``node``: a node of its own (a projector's pose and frustum).
    ``dome``: for an equirect environment, its turn about +Y in degrees (``rotate_y_deg``):
    a viewer can show its texture as a latlong dome (USD's DomeLight, DESIGN §26)."""

    kind: Literal["uv", "attribute"]
    uv: F64 | None = None
    transforms: tuple[F64, ...] = ()
    attribute: str = ""
    note: str | None = None
    node: GltfNode | None = None
    dome: float | None = None


class Effect(ABC, Generic[L, O]):
    schema: ClassVar[type[LayerBase]]
    components: ClassVar[tuple[str, ...]]
    # (suffix, component count) of each npz array: ``layer{i}{suffix}``
    export_parts: ClassVar[tuple[tuple[str, int], ...]] = ()

    @property
    def name(self) -> str:
        return effect_name(self.schema)

    @abstractmethod
    def options(self, layer: L, knobs: QualityKnobs) -> O: ...

    def stage(self, options: O, texgen_stage: str) -> str:
        """Where this layer's texgen runs: the scene's ``texgen_stage`` unless an option
        forces one."""
        return texgen_stage

    @abstractmethod
    def inputs(self, options: O) -> tuple[Varying, ...]: ...

    @abstractmethod
    def outputs(self, options: O) -> tuple[Varying, ...]: ...

    @abstractmethod
    def uniforms(self, layer: L, env: Env, t: float) -> dict[str, F64]: ...

    def sample_uniforms(self, layer: L) -> dict[str, Any]:
        return {}

    @abstractmethod
    def coords(self, layer: L, env: Env, surface: Surface, t: float) -> tuple[F64, Mask]: ...

    def fragment(self, layer: L, env: Env, surface: Surface, t: float) -> Fragment:
        """Default: the coordinates themselves, applying everywhere (an invalid texel is
        still drawn), unscaled."""
        st, _ = self.coords(layer, env, surface, t)
        n = len(surface)
        return Fragment(st, np.ones(n, dtype=bool), np.ones(n))

    def pose(self, layer: L, env: Env, t: float) -> F64 | None:
        """The layer's own pose at ``t`` where it has one (a projector's), for the static-view
        test of frame coherence (DESIGN §21): default none."""
        return None

    def depth_view(self, layer: L, env: Env) -> DepthView | None:
        """The depth pass the layer needs before its frames are drawn (default: none)."""
        return None

    def sampler(self, options: O) -> str:
        """The GLSL sampler type of the layer's texture."""
        return "sampler2D"

    def address(self, layer: L) -> tuple[str, str]:
        """The address mode along s and along t (``schemas.layers.Address``)."""
        return (layer.address, layer.address)

    def periodic(self, layer: L) -> tuple[bool, bool]:
        """Whether the layer's s and t wrap by themselves (a step of a whole period between
        neighbouring samples is no step): default neither."""
        return (False, False)

    def texels(
        self,
        layer: L,
        texture: Texture,
        fragment: Fragment,
        beside: tuple[Fragment, Fragment] | None,
        chains: Chains,
    ) -> F64:
        """The reference renderer's filtered texel per sample (float64, (n, 4)): the layer's
        2D texture at ``fragment.st`` with its filter and address; trilinear takes its mip
        level from ``beside``, the fragments one output pixel to the side and above.
        ``chains`` keeps mip chains across calls (key: what the effect chooses)."""
        chain = chains.get(layer.texture)
        if chain is None:
            chain = chains[layer.texture] = mip_chain(texture.pixels.astype(np.float64))
        rho = None
        if beside is not None:
            size = (texture.width, texture.height)
            near = (beside[0].st, beside[1].st)
            rho = footprint(fragment.st, near, size, self.periodic(layer))
        border = np.array(layer.border_color, dtype=np.float64)
        return sample(chain, fragment.st, layer.filter, self.address(layer), border, rho)

    def gltf(self, layer: L, env: Env, coords: F64, times: list[float]) -> GltfCarrier:
        """How the layer travels in a glb, given its frame-0 coordinates at the vertices
        (V, C) and the frame times. Default: the coordinates as a raw attribute named for the
        effect."""
        return GltfCarrier("attribute", uv=coords, attribute=self.name.upper())

    def view_dependent(self, layer: L) -> bool:
        """Whether the coordinates depend on the camera's view (a turntable changes them
        each frame). Default: they do."""
        return True

    def reads(self, layer: L) -> frozenset[str]:
        """Mesh attributes the layer reads besides positions (the schema knows: it checks an
        inline mesh has them)."""
        return layer.reads()
