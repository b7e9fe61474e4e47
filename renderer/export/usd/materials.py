"""The usd's material (DESIGN §26): one ``UsdPreviewSurface`` with an unlit look —
``diffuseColor`` 0, no specular lobe, ``emissiveColor`` from the first layer a viewer can
sample (its combine with ``base_color`` as the ``UsdUVTexture``'s scale and bias), else
``base_color`` — and, per layer that travels on a uv set, a ``UsdPrimvarReader_float2``
(``varname`` a string) → ``UsdTransform2d`` (its texture matrix, ``animation``) →
``UsdUVTexture`` (its image inside the file, its wrap, sRGB). The texture files, one per
texture name, written once."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from pxr import Gf, Sdf, Tf, Usd, UsdShade

from renderer.export.images import png
from renderer.export.usd.animation import Keys, author_transform2d
from renderer.export.usd.stage import MESH, ROOT
from renderer.textures import Texture
from schemas.layers import LayerBase

if TYPE_CHECKING:
    from schemas.scene import Scene

MATERIAL = f"{ROOT}/Materials/texgen"
TEXTURES = "textures"
WRAP = {"repeat": "repeat", "mirror": "mirror", "edge": "clamp", "border": "black"}


@dataclass
class Textures:
    """The image files the usd refers to: ``textures/<name>.png`` (a name made a valid file
    name, made unique), each written once; their bytes, for the package or the folder."""

    sources: dict[str, Texture]
    files: dict[str, bytes] = field(default_factory=dict)  # relative path → PNG bytes
    paths: dict[str, tuple[str, bool]] = field(default_factory=dict)  # name → (path, alpha)

    def path(self, name: str, texture: Texture | None = None) -> tuple[str, bool]:
        """The relative path of texture ``name`` (or of ``texture``, under that name) and
        whether its image has texels that are not opaque."""
        if name not in self.paths:
            data, alpha = png(texture if texture is not None else self.sources[name])
            stem = Tf.MakeValidIdentifier(name)
            rel = f"{TEXTURES}/{stem}.png"
            k = 1
            while rel in self.files:
                k += 1
                rel = f"{TEXTURES}/{stem}_{k}.png"
            self.files[rel] = data
            self.paths[name] = (rel, alpha)
        return self.paths[name]


@dataclass(frozen=True)
class Sampled:
    """A layer's texture node: its index, layer, the node, the primvar it reads, whether its
    image has texels that are not opaque, and whether it is the layer's bake."""

    index: int
    layer: LayerBase
    texture: UsdShade.Shader
    primvar: str
    alpha: bool
    baked: bool = False


def _shader(stage: Usd.Stage, name: str, ident: str) -> UsdShade.Shader:
    shader = UsdShade.Shader.Define(stage, f"{MATERIAL}/{name}")
    shader.CreateIdAttr(ident)
    return shader


class Materials:
    """The material of ``stage``: each layer's network, then the surface."""

    def __init__(self, stage: Usd.Stage, textures: Textures) -> None:
        self.stage, self.textures = stage, textures
        self.material = UsdShade.Material.Define(stage, MATERIAL)

    def network(
        self,
        i: int,
        layer: LayerBase,
        address: tuple[str, str],
        primvar: str,
        keys: Keys | None,
        codes: list[float],
        *,
        bake: NDArray[np.float32] | None = None,
    ) -> tuple[Sampled, list[str]]:
        """Layer i's reader → transform → texture nodes (``bake``: its bake image, top row
        first, sampled as it is on ``primvar``); the inputs that are animated."""
        stage = self.stage
        name = f"layer{i}" if bake is None else f"layer{i}_bake"
        reader = _shader(stage, f"{name}_st", "UsdPrimvarReader_float2")
        reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(primvar)
        st = reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
        animated: list[str] = []
        if keys is not None:
            transform = _shader(stage, f"{name}_transform", "UsdTransform2d")
            transform.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(st)
            animated = author_transform2d(transform, keys, codes, f"/layers/{i}")
            st = transform.CreateOutput("result", Sdf.ValueTypeNames.Float2)
        texture = _shader(stage, f"{name}_texture", "UsdUVTexture")
        if bake is None:
            rel, alpha = self.textures.path(layer.texture)
        else:
            image = Texture(np.ascontiguousarray(bake[::-1]))
            rel, alpha = self.textures.path(f"bake_layer{i}", image)
            address = ("edge", "edge")
        texture.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(rel))
        texture.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st)
        for axis, mode in zip(("wrapS", "wrapT"), address, strict=True):
            texture.CreateInput(axis, Sdf.ValueTypeNames.Token).Set(WRAP[mode])
        texture.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
        texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        texture.CreateOutput("a", Sdf.ValueTypeNames.Float)
        return Sampled(i, layer, texture, primvar, alpha, bake is not None), animated

    def surface(self, scene: Scene, base: Sampled | None, layers: int) -> tuple[bool, str | None]:
        """The UsdPreviewSurface, bound to the mesh; whether a viewer's colour is Texgen's
        exactly, and why not."""
        surface = _shader(self.stage, "surface", "UsdPreviewSurface")
        inp = surface.CreateInput
        inp("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
        inp("specularColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.0))
        inp("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.0))
        inp("roughness", Sdf.ValueTypeNames.Float).Set(1.0)
        emissive = inp("emissiveColor", Sdf.ValueTypeNames.Color3f)
        opacity = inp("opacity", Sdf.ValueTypeNames.Float)
        c = np.array(scene.base_color, dtype=np.float64)
        exact, why = True, None
        if base is None:
            emissive.Set(Gf.Vec3f(*map(float, c[:3])))
            opacity.Set(float(c[3]))
        else:
            exact, why = _combine(base, c, emissive, opacity)
            if layers > 1 and exact:
                exact = False
                why = "one surface texture: only the first layer a viewer samples is shown"
        out = self.material.CreateSurfaceOutput()
        out.ConnectToSource(surface.ConnectableAPI(), "surface")
        mesh = self.stage.GetPrimAtPath(MESH)
        UsdShade.MaterialBindingAPI.Apply(mesh).Bind(self.material)
        return exact, why


def _combine(
    base: Sampled, c: NDArray[np.float64], emissive: UsdShade.Input, opacity: UsdShade.Input
) -> tuple[bool, str | None]:
    """Texgen's combine of the texel s with ``base_color`` c at strength k, as the texture
    node's ``scale`` · s + ``bias``: replace c(1 − k) + k·s, modulate c(1 − k) + c·k·s (both
    exact, alpha too); add c + k·s and mix c(1 − k) + k·s in rgb with alpha c.a (exact where
    the image is opaque: Texgen weighs them by the texel's alpha)."""
    layer, tex = base.layer, base.texture
    k = float(layer.strength)
    exact, why = True, None
    if layer.combine in ("replace", "mix"):
        k = min(max(k, 0.0), 1.0)
    if layer.combine == "replace":
        scale, bias = np.full(4, k), c * (1.0 - k)
    elif layer.combine == "modulate":
        scale, bias = c * k, c * (1.0 - k)
    elif layer.combine == "add":
        scale, bias = np.array([k, k, k, 0.0]), np.array([*c[:3], c[3]])
    else:  # mix
        scale, bias = np.array([k, k, k, 0.0]), np.array([*(c[:3] * (1.0 - k)), c[3]])
    if layer.combine in ("add", "mix") and base.alpha:
        exact, why = False, f"layer {base.index} combines by {layer.combine} with texel alpha"
    if base.baked:
        exact, why = False, f"layer {base.index}'s bake (colour × strength) is shown as it is"
        scale, bias = np.ones(4), np.zeros(4)
    if layer.address == "border" and np.any(np.array(layer.border_color) != 0):
        exact, why = False, f"layer {base.index}'s border colour is not black (USD: black)"
    tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*map(float, scale)))
    tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*map(float, bias)))
    emissive.ConnectToSource(tex.ConnectableAPI(), "rgb")
    if scale[3] == 0.0:
        opacity.Set(float(bias[3]))
    else:
        opacity.ConnectToSource(tex.ConnectableAPI(), "a")
    return exact, why
