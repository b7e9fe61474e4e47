"""The glb's materials and transforms: each layer's texture (one PNG image per texture name,
a sampler per address and filter), a bake's texture, the one ``KHR_materials_unlit`` material
(``base_color`` and the first layer glTF can sample as baseColorTexture), a texture matrix as
``KHR_texture_transform`` (F · A · F, F = [[1, 0, 0], [0, −1, 1], [0, 0, 1]]) and a node's
translation, rotation and scale."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pygltflib as gl
from numpy.typing import NDArray

from renderer.effects.base import GltfCarrier
from renderer.effects.registry import effect_of
from renderer.export.glb.accessors import Document, f32
from renderer.export.gltf_math import FLIP, decompose
from renderer.export.images import png
from renderer.textures import Texture
from renderer.transforms import trs_of
from schemas.layers import LayerBase

if TYPE_CHECKING:
    from schemas.scene import Scene

F64 = NDArray[np.float64]

WRAP = {"repeat": gl.REPEAT, "mirror": gl.MIRRORED_REPEAT, "edge": gl.CLAMP_TO_EDGE}
MIN_FILTER = {"nearest": gl.NEAREST, "linear": gl.LINEAR, "trilinear": gl.LINEAR_MIPMAP_LINEAR}
UNLIT, TRANSFORM = "KHR_materials_unlit", "KHR_texture_transform"
PNG = "image/png"


def texture_transform(a: F64, pointer: str = "") -> dict[str, Any]:
    """KHR_texture_transform of the GL-convention 3×3 ``a`` (T · R(θ) · S): glTF's matrix is
    F · A · F, whose offset is its translation; rotation θ and scale are A's. Defaults are left
    out (a viewer that sees ``rotation`` may switch to another code path: three.js does)."""
    parts = trs_of(a)
    if parts is None:
        raise ValueError("a texture matrix with shear has no KHR_texture_transform")
    _, theta, scale = parts
    g = FLIP @ a @ FLIP
    f32(np.concatenate([g[:2, 2], scale, [theta]]), pointer, "the texture transform")
    out: dict[str, Any] = {}
    if np.any(g[:2, 2] != 0):
        out["offset"] = [float(v) for v in g[:2, 2]]
    if theta != 0:
        out["rotation"] = theta
    if np.any(scale != 1):
        out["scale"] = [float(v) for v in scale]
    return out


def node_trs(node: gl.Node, m: F64, pointer: str, what: str) -> bool:
    """``node``'s translation, rotation and scale from ``m``; False where a node cannot hold
    it (shear); a SceneError at ``pointer`` where float32 cannot."""
    parts = decompose(m)
    if parts is None:
        return False
    t, q, s = parts
    f32(np.concatenate([t, s]), pointer, what)
    if np.any(t != 0):
        node.translation = [float(v) for v in t]
    if np.any(q[:3] != 0):
        node.rotation = [float(v) for v in q]
    if np.abs(s - 1.0).max() > 1e-12:  # a rigid pose stays without scale (not 0.9999…)
        node.scale = [float(v) for v in s]
    return True


@dataclass(frozen=True)
class Base:
    """The layer in the material's baseColorTexture: its index, its glTF texture and uv set,
    how it travels, and whether its image has texels that are not opaque."""

    index: int
    layer: LayerBase
    texture: int
    tex_coord: int
    carrier: GltfCarrier
    transform: dict[str, Any] | None  # KHR_texture_transform at frame 0, None: none
    alpha: bool
    baked: bool = False  # the texture is the layer's bake: colour × strength, alpha = applies


class Materials:
    """The images, samplers and textures of ``d`` (each written once) and its material."""

    def __init__(self, d: Document, textures: dict[str, Texture]) -> None:
        self.d = d
        self.sources = textures
        self.images: dict[str, tuple[int, bool]] = {}  # texture name → (image, alpha)
        self.textures: dict[tuple[str, tuple[str, str], str], tuple[int, bool]] = {}  # + sampler

    def _image(self, name: str, tex: Texture) -> tuple[int, bool]:
        data, alpha = png(tex)
        view = self.d.buf.view(data)
        self.d.doc.images.append(gl.Image(name=name, bufferView=view, mimeType=PNG))
        return len(self.d.doc.images) - 1, alpha

    def texture(self, layer: LayerBase) -> tuple[int, bool]:
        """The glTF texture of a layer's texture and sampler (one image per texture name),
        and whether its image has any texel that is not opaque."""
        doc = self.d.doc
        along = effect_of(layer).address(layer)
        key = (layer.texture, along, layer.filter)
        if key in self.textures:
            return self.textures[key]
        if layer.texture not in self.images:
            self.images[layer.texture] = self._image(layer.texture, self.sources[layer.texture])
        image, alpha = self.images[layer.texture]
        wrap_s, wrap_t = (WRAP.get(a, gl.CLAMP_TO_EDGE) for a in along)
        doc.samplers.append(
            gl.Sampler(
                magFilter=gl.NEAREST if layer.filter == "nearest" else gl.LINEAR,
                minFilter=MIN_FILTER[layer.filter],
                wrapS=wrap_s,
                wrapT=wrap_t,
            )
        )
        sampler = len(doc.samplers) - 1
        doc.textures.append(gl.Texture(name=layer.texture, source=image, sampler=sampler))
        self.textures[key] = (len(doc.textures) - 1, alpha)
        return self.textures[key]

    def bake_texture(self, i: int, image: NDArray[np.float32]) -> tuple[int, bool]:
        """The glTF texture of layer i's bake (``output.bake``): its image (top row first)
        as a PNG, sampled linearly, clamped to the edge, on TEXCOORD_0."""
        doc = self.d.doc
        name = f"bake_layer{i}"
        source, alpha = self._image(name, Texture(np.ascontiguousarray(image[::-1])))
        doc.samplers.append(
            gl.Sampler(
                magFilter=gl.LINEAR, minFilter=gl.LINEAR, wrapS=gl.CLAMP_TO_EDGE,
                wrapT=gl.CLAMP_TO_EDGE,
            )
        )  # fmt: skip
        doc.textures.append(gl.Texture(name=name, source=source, sampler=len(doc.samplers) - 1))
        return len(doc.textures) - 1, alpha

    def material(self, scene: Scene, base: Base | None) -> tuple[bool, str | None]:
        """The unlit material; whether its colour is Texgen's exactly (for a single layer),
        and why not."""
        self.d.extension(UNLIT)
        colour = list(scene.base_color)
        pbr = gl.PbrMetallicRoughness(metallicFactor=0.0, roughnessFactor=1.0)
        exact, why = True, None
        blend = colour[3] < 1.0
        if base is not None:
            layer = base.layer
            info = gl.TextureInfo(index=base.texture, texCoord=base.tex_coord or None)
            if base.transform is not None:
                self.d.extension(TRANSFORM)
                info.extensions = {TRANSFORM: base.transform}
            pbr.baseColorTexture = info
            if layer.combine == "replace" and layer.strength >= 1.0:
                colour = [1.0, 1.0, 1.0, 1.0]
                blend = False
            elif not (layer.combine == "modulate" and layer.strength == 1.0):
                exact = False
                why = f"layer {base.index} combines by {layer.combine} at strength {layer.strength}"
            if layer.address == "border" and not base.baked:  # a bake holds its border
                exact = False
                why = f"layer {base.index} uses a border colour (glTF clamps to the edge)"
            blend = blend or base.alpha
        clamped = [min(max(c, 0.0), 1.0) for c in colour]  # glTF's factor is in [0, 1]
        if clamped != colour:
            exact, why = False, "base_color is outside [0, 1], which glTF's factor cannot hold"
            self.d.notes.append(f"base_color {colour} clamped to {clamped}")
        if clamped != [1.0, 1.0, 1.0, 1.0]:
            pbr.baseColorFactor = clamped
        self.d.doc.materials.append(
            gl.Material(
                name="texgen",
                pbrMetallicRoughness=pbr,
                doubleSided=True,  # Texgen draws both faces
                alphaMode=gl.BLEND if blend else gl.OPAQUE,
                extensions={UNLIT: {}},
            )
        )
        return exact, why
