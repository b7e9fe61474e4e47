"""scene.glb (DESIGN §15): the mesh as loaded, each layer as glTF can carry it, the camera.

- One primitive in the coordinate export's vertex order: POSITION, NORMAL, TEXCOORD_0 = the
  mesh uvs (glTF orientation, v = 1 − t), indices.
- Each layer as its effect says (``Effect.gltf``): a uv set glTF samples — the mesh's own, or
  a baked TEXCOORD_k — with its texture matrix as ``KHR_texture_transform`` (from F · A · F,
  F = [[1, 0, 0], [0, −1, 1], [0, 0, 1]]) and, when it moves, ``KHR_animation_pointer``
  channels over the frame times; or a raw application-specific attribute
  (``_TEXGEN_STRQ_i`` for a projector's (s, t, r, q)).
- One ``KHR_materials_unlit`` material (Texgen shades unlit): ``base_color`` and the first
  layer glTF can sample as baseColorTexture (core glTF has one base colour texture); every
  layer's texture is in the file, and every layer is described in ``extras.texgen.layers``.
- The camera as a camera node (a turntable as its node's animation); a layer's own node where
  its effect has one (a projector: its pose, a camera of its frustum; ``layer<i>``), described
  in ``extras.texgen.nodes``.

Written with pygltflib. Every glb the tests write passes the Khronos glTF-Validator with no
error and no warning (``tests/gltf``)."""

from __future__ import annotations

import math
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pygltflib as gl
from numpy.typing import ArrayLike, NDArray

from renderer import texgen
from renderer import transforms as tf
from renderer.effects.base import GltfCarrier, GltfNode
from renderer.effects.registry import effect_of
from renderer.env import view_matrix
from renderer.export.gltf_math import (
    FLIP,
    camera_of_projection,
    decompose,
    fits,
    lens_values,
    transform_keys,
)
from renderer.meshes import unit_normals
from renderer.textures import Texture, linear_to_srgb
from renderer.transforms import trs_of
from schemas import SceneError
from schemas.camera import LookAtCamera
from schemas.layers import LayerBase

if TYPE_CHECKING:
    from renderer.export import LayerCoords
    from renderer.inputs import Inputs
    from schemas.scene import Scene

F64 = NDArray[np.float64]

GLB_FILE = "scene.glb"

WRAP = {"repeat": gl.REPEAT, "mirror": gl.MIRRORED_REPEAT, "edge": gl.CLAMP_TO_EDGE}
MIN_FILTER = {"nearest": gl.NEAREST, "linear": gl.LINEAR, "trilinear": gl.LINEAR_MIPMAP_LINEAR}
UNLIT, TRANSFORM, POINTER = "KHR_materials_unlit", "KHR_texture_transform", "KHR_animation_pointer"
PNG = "image/png"
BASE_TEXTURE = "/materials/0/pbrMetallicRoughness/baseColorTexture/extensions/" + TRANSFORM


class _Buffer:
    """The binary chunk: buffer views (4-byte aligned) and accessors over them."""

    def __init__(self, doc: gl.GLTF2) -> None:
        self.doc = doc
        self.data = bytearray()

    def view(self, raw: bytes, target: int | None = None) -> int:
        self.data.extend(b"\0" * (-len(self.data) % 4))
        self.doc.bufferViews.append(
            gl.BufferView(buffer=0, byteOffset=len(self.data), byteLength=len(raw), target=target)
        )
        self.data.extend(raw)
        return len(self.doc.bufferViews) - 1

    def accessor(
        self, array: NDArray[Any], kind: str, target: int | None = None, bounds: bool = False
    ) -> int:
        """An accessor of ``array`` (float32, uint16 or uint32; (n,) or (n, C))."""
        component = {
            np.dtype(np.float32): gl.FLOAT,
            np.dtype(np.uint16): gl.UNSIGNED_SHORT,
            np.dtype(np.uint32): gl.UNSIGNED_INT,
        }[array.dtype]
        array = np.ascontiguousarray(array)
        flat = array.reshape(len(array), -1)
        lo = hi = None
        if bounds:
            lo = [float(v) for v in flat.min(axis=0)]
            hi = [float(v) for v in flat.max(axis=0)]
        self.doc.accessors.append(
            gl.Accessor(
                bufferView=self.view(array.tobytes(), target),
                componentType=component,
                count=len(array),
                type=kind,
                min=lo,
                max=hi,
            )
        )
        return len(self.doc.accessors) - 1


def _f32(a: ArrayLike, pointer: str, what: str) -> NDArray[np.float32]:
    """``a`` as float32, or a SceneError at ``pointer`` where glTF's float32 cannot hold it."""
    v = np.asarray(a, dtype=np.float64)
    if not fits(v):
        raise SceneError.at(
            pointer, f"{what} is beyond float32 (|x| ≤ 3.4e38), which scene.glb stores"
        )
    return np.ascontiguousarray(v, dtype=np.float32)


def _gltf_uv(st: F64, pointer: str, what: str) -> NDArray[np.float32]:
    """GL (s, t) → glTF (u, v) = (s, 1 − t)."""
    return _f32(np.column_stack([st[:, 0], 1.0 - st[:, 1]]), pointer, what)


def texture_transform(a: F64, pointer: str = "") -> dict[str, Any]:
    """KHR_texture_transform of the GL-convention 3×3 ``a`` (T · R(θ) · S): glTF's matrix is
    F · A · F, whose offset is its translation; rotation θ and scale are A's. Defaults are left
    out (a viewer that sees ``rotation`` may switch to another code path: three.js does)."""
    parts = trs_of(a)
    if parts is None:
        raise ValueError("a texture matrix with shear has no KHR_texture_transform")
    _, theta, scale = parts
    g = FLIP @ a @ FLIP
    _f32(np.concatenate([g[:2, 2], scale, [theta]]), pointer, "the texture transform")
    out: dict[str, Any] = {}
    if np.any(g[:2, 2] != 0):
        out["offset"] = [float(v) for v in g[:2, 2]]
    if theta != 0:
        out["rotation"] = theta
    if np.any(scale != 1):
        out["scale"] = [float(v) for v in scale]
    return out


def _node_trs(node: gl.Node, m: F64, pointer: str, what: str) -> bool:
    """``node``'s translation, rotation and scale from ``m``; False where a node cannot hold
    it (shear); a SceneError at ``pointer`` where float32 cannot."""
    parts = decompose(m)
    if parts is None:
        return False
    t, q, s = parts
    _f32(np.concatenate([t, s]), pointer, what)
    if np.any(t != 0):
        node.translation = [float(v) for v in t]
    if np.any(q[:3] != 0):
        node.rotation = [float(v) for v in q]
    if np.abs(s - 1.0).max() > 1e-12:  # a rigid pose stays without scale (not 0.9999…)
        node.scale = [float(v) for v in s]
    return True


def key_times(times: list[float]) -> F64 | None:
    """The frame times as glTF key times (from 0: a negative start is shifted, and said so in
    extras), or None where they do not increase strictly as float32."""
    t = np.asarray(times, dtype=np.float64)
    if len(t) < 2 or not np.all(np.diff(t) > 0):
        return None
    t = t - min(t[0], 0.0)
    if not fits(t) or not np.all(np.diff(t.astype(np.float32)) > 0):
        return None
    return np.asarray(t, dtype=np.float64)


def _png(tex: Texture) -> tuple[bytes, bool]:
    """The texture as an sRGB 8-bit PNG, top row first (glTF's image orientation), and
    whether any texel is not opaque. A cube map is one 6n × n strip of its faces in GL's
    order (+X, −X, +Y, −Y, +Z, −Z), each face's first row at the top."""
    from renderer.encode import write_png_oiio

    px = np.concatenate(list(tex.pixels), axis=1) if tex.cube else tex.pixels[::-1]
    rgb = np.rint(linear_to_srgb(px[..., :3]) * 255.0)
    alpha = np.rint(np.clip(px[..., 3:], 0.0, 1.0) * 255.0)
    pixels = np.ascontiguousarray(np.concatenate([rgb, alpha], axis=-1), dtype=np.uint8)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "texture.png"
        write_png_oiio(path, pixels, 6)
        return path.read_bytes(), bool(pixels[..., 3].min() < 255)


@dataclass(frozen=True)
class _Base:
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


class _Writer:
    def __init__(
        self,
        scene: Scene,
        inputs: Inputs,
        coords: list[LayerCoords],
        bakes: dict[int, NDArray[np.float32]] | None = None,
    ) -> None:
        self.scene, self.inputs = scene, inputs
        self.bakes = bakes or {}
        self.frame0 = {lc.index: np.asarray(lc.coords[0], dtype=np.float64) for lc in coords}
        self.doc = gl.GLTF2(
            asset=gl.Asset(version="2.0", generator="Texgen"),
            scene=0,
            scenes=[gl.Scene(nodes=[])],
            buffers=[gl.Buffer(byteLength=0)],
        )
        self.buf = _Buffer(self.doc)
        self.used: list[str] = []
        self.notes: list[str] = []
        self.images: dict[str, tuple[int, bool]] = {}  # texture name → (image, alpha)
        self.textures: dict[tuple[str, tuple[str, str], str], tuple[int, bool]] = {}  # + sampler
        self.pending_nodes: list[tuple[int, GltfNode]] = []  # added after the scene's camera
        self.keys = key_times(scene.times())
        self.time_inputs: dict[bytes, int] = {}  # key times → their accessor

    def extension(self, name: str) -> None:
        if name not in self.used:
            self.used.append(name)

    def node(self, node: gl.Node) -> int:
        self.doc.nodes.append(node)
        self.doc.scenes[0].nodes.append(len(self.doc.nodes) - 1)
        return len(self.doc.nodes) - 1

    # ---- the mesh -------------------------------------------------------------------------

    def primitive(self) -> gl.Primitive:
        mesh, buf = self.inputs.mesh, self.buf
        positions = mesh.positions
        normals = mesh.normals
        model = self.inputs.env.model
        node = gl.Node(name="mesh", mesh=0)
        baked = False
        if not _node_trs(node, model, "/model", "the model matrix"):  # shear: bake it
            positions = (texgen.homogeneous(positions) @ model.T)[:, :3]
            normals = unit_normals(normals @ tf.normal_matrix(model)[:3, :3].T)
            self.notes.append("the model matrix has shear: baked into POSITION and NORMAL")
            baked = True
        self.node(node)
        normals32 = np.ascontiguousarray(normals, dtype=np.float32)  # unit or zero
        length = np.linalg.norm(normals32, axis=1)
        zero = ~(length > 0.5)
        if zero.any():  # glTF normals are unit length; Texgen's may be zero (none defined)
            normals32[zero] = (0.0, 0.0, 1.0)
            self.notes.append(
                f"{int(zero.sum())} vertices have no normal (zero in Texgen): NORMAL (0, 0, 1)"
            )
        normals32 /= np.linalg.norm(normals32, axis=1, keepdims=True)
        attrs = gl.Attributes(
            POSITION=buf.accessor(
                _f32(
                    positions, "/mesh", "a vertex position" + (" after the model" if baked else "")
                ),
                gl.VEC3,
                gl.ARRAY_BUFFER,
                bounds=True,
            ),
            NORMAL=buf.accessor(normals32, gl.VEC3, gl.ARRAY_BUFFER),
        )
        self.sets = 0
        if mesh.uvs is not None:
            uv0 = _gltf_uv(mesh.uvs, "/mesh", "a uv")
            attrs.TEXCOORD_0 = buf.accessor(uv0, gl.VEC2, gl.ARRAY_BUFFER)
            self.sets = 1
        index = np.uint16 if len(positions) < 0xFFFF else np.uint32
        indices = buf.accessor(
            mesh.indices.reshape(-1).astype(index), gl.SCALAR, gl.ELEMENT_ARRAY_BUFFER
        )
        self.attrs = attrs
        return gl.Primitive(attributes=attrs, indices=indices, mode=gl.TRIANGLES, material=0)

    def uv_set(self, uv: F64, pointer: str) -> int:
        k = self.sets
        data = _gltf_uv(uv, pointer, "a baked coordinate")
        setattr(self.attrs, f"TEXCOORD_{k}", self.buf.accessor(data, gl.VEC2, gl.ARRAY_BUFFER))
        self.sets += 1
        return k

    # ---- textures -------------------------------------------------------------------------

    def texture(self, layer: LayerBase) -> tuple[int, bool]:
        """The glTF texture of a layer's texture and sampler (one image per texture name),
        and whether its image has any texel that is not opaque."""
        along = effect_of(layer).address(layer)
        key = (layer.texture, along, layer.filter)
        if key in self.textures:
            return self.textures[key]
        if layer.texture not in self.images:
            data, alpha = _png(self.inputs.textures[layer.texture])
            view = self.buf.view(data)
            self.doc.images.append(gl.Image(name=layer.texture, bufferView=view, mimeType=PNG))
            self.images[layer.texture] = (len(self.doc.images) - 1, alpha)
        image, alpha = self.images[layer.texture]
        wrap_s, wrap_t = (WRAP.get(a, gl.CLAMP_TO_EDGE) for a in along)
        self.doc.samplers.append(
            gl.Sampler(
                magFilter=gl.NEAREST if layer.filter == "nearest" else gl.LINEAR,
                minFilter=MIN_FILTER[layer.filter],
                wrapS=wrap_s,
                wrapT=wrap_t,
            )
        )
        sampler = len(self.doc.samplers) - 1
        self.doc.textures.append(gl.Texture(name=layer.texture, source=image, sampler=sampler))
        self.textures[key] = (len(self.doc.textures) - 1, alpha)
        return self.textures[key]

    def bake_texture(self, i: int) -> tuple[int, bool]:
        """The glTF texture of layer i's bake (``output.bake``): its image (top row first)
        as a PNG, sampled linearly, clamped to the edge, on TEXCOORD_0."""
        image = self.bakes[i]
        tex = Texture(np.ascontiguousarray(image[::-1]))
        data, alpha = _png(tex)
        view = self.buf.view(data)
        name = f"bake_layer{i}"
        self.doc.images.append(gl.Image(name=name, bufferView=view, mimeType=PNG))
        self.doc.samplers.append(
            gl.Sampler(
                magFilter=gl.LINEAR, minFilter=gl.LINEAR, wrapS=gl.CLAMP_TO_EDGE,
                wrapT=gl.CLAMP_TO_EDGE,
            )
        )  # fmt: skip
        self.doc.textures.append(
            gl.Texture(
                name=name, source=len(self.doc.images) - 1, sampler=len(self.doc.samplers) - 1
            )
        )
        return len(self.doc.textures) - 1, alpha

    # ---- layers ---------------------------------------------------------------------------

    def layers(self) -> tuple[list[dict[str, Any]], _Base | None]:
        """Each layer's carrier written; its description for extras; the baseColorTexture."""
        times = self.scene.times()
        described, base = [], None
        for i, layer in enumerate(self.scene.layers):
            effect = effect_of(layer)
            carrier: GltfCarrier = effect.gltf(layer, self.inputs.env, self.frame0[i], times)
            texture, alpha = self.texture(layer)
            gltf: dict[str, Any] = {"texture": texture}
            pointer = f"/layers/{i}"
            if carrier.kind == "uv":
                k = 0 if carrier.uv is None else self.uv_set(carrier.uv, pointer)
                gltf["texCoord"] = k
                transform = None
                if carrier.transforms:
                    transform = texture_transform(carrier.transforms[0], pointer)
                    gltf[TRANSFORM] = transform
                if len(carrier.transforms) > 1:
                    gltf["keys"] = len(carrier.transforms)
                if base is None:
                    base = _Base(i, layer, texture, k, carrier, transform, alpha)
                    gltf["as"] = "baseColorTexture"
                else:
                    gltf["as"] = f"TEXCOORD_{k}"
            else:
                name = f"_TEXGEN_{carrier.attribute}_{i}"
                assert carrier.uv is not None
                setattr(
                    self.attrs,
                    name,
                    self.buf.accessor(
                        _f32(carrier.uv, pointer, "a coordinate"), _vec(carrier.uv), gl.ARRAY_BUFFER
                    ),
                )
                gltf["as"] = name
                if i in self.bakes and self.sets:  # its bake, sampled on the mesh's uvs
                    baked, alpha = self.bake_texture(i)
                    gltf["bake"] = {"texture": baked, "texCoord": 0}
                    if base is None:
                        bake = GltfCarrier("uv", note="its bake (output.bake) on TEXCOORD_0")
                        base = _Base(i, layer, baked, 0, bake, None, alpha, baked=True)
                        gltf["bake"]["as"] = "baseColorTexture"
            if carrier.note:
                gltf["note"] = carrier.note
            if carrier.node is not None:
                self.pending_nodes.append((i, carrier.node))
            described.append({"index": i, **layer.model_dump(mode="json"), "gltf": gltf})
        return described, base

    def material(self, base: _Base | None) -> tuple[bool, str | None]:
        """The unlit material; whether its colour is Texgen's exactly (for a single layer),
        and why not."""
        self.extension(UNLIT)
        colour = list(self.scene.base_color)
        pbr = gl.PbrMetallicRoughness(metallicFactor=0.0, roughnessFactor=1.0)
        exact, why = True, None
        blend = colour[3] < 1.0
        if base is not None:
            layer = base.layer
            info = gl.TextureInfo(index=base.texture, texCoord=base.tex_coord or None)
            if base.transform is not None:
                self.extension(TRANSFORM)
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
            self.notes.append(f"base_color {colour} clamped to {clamped}")
        if clamped != [1.0, 1.0, 1.0, 1.0]:
            pbr.baseColorFactor = clamped
        self.doc.materials.append(
            gl.Material(
                name="texgen",
                pbrMetallicRoughness=pbr,
                doubleSided=True,  # Texgen draws both faces
                alphaMode=gl.BLEND if blend else gl.OPAQUE,
                extensions={UNLIT: {}},
            )
        )
        return exact, why

    # ---- cameras --------------------------------------------------------------------------

    def camera(self) -> None:
        scene, env = self.scene, self.inputs.env
        out = scene.output
        cam: dict[str, Any] | None
        if isinstance(scene.camera, LookAtCamera):  # the scene's own numbers, not re-derived
            c = scene.camera
            aspect = c.aspect or out.width / out.height
            lens = {"yfov": math.radians(c.fov_y_deg), "aspectRatio": aspect,
                    "znear": c.near, "zfar": c.far}  # fmt: skip
            cam = {"type": "perspective", "perspective": lens}
            _f32(lens_values(cam), "/camera", "the camera's lens")
        else:
            cam = camera_of_projection(env.proj)
            if cam is not None and not fits(lens_values(cam)):
                cam = None  # derived from the matrix: no camera rather than none of the rest
        node = gl.Node(name="camera")
        world = tf.inverse_affine(env.view)
        if (
            cam is None
            or world is None
            or not _node_trs(node, world, "/camera", "the camera's pose")
        ):
            self.notes.append("the camera's matrices are not a glTF camera: no camera node")
            return
        self.doc.cameras.append(gl.Camera.from_dict({**cam, "name": "camera"}))
        node.camera = len(self.doc.cameras) - 1
        index = self.node(node)
        orbit = scene.orbit()
        if orbit is not None and orbit.frames > 1:
            self.orbit(index)

    def orbit(self, node: int) -> None:
        """A turntable: the camera node's translation and rotation at each frame's time."""
        times = self.keys
        if times is None:
            times = np.arange(len(self.scene.times()), dtype=np.float64) / self.scene.fps()
            self.notes.append(
                "the turntable is keyed at frame / fps (its frame times do not increase)"
            )
        poses = [tf.inverse_affine(view_matrix(self.scene, k)) for k in range(len(times))]
        assert all(p is not None for p in poses)  # a turntable's look-at views are rigid
        parts = [decompose(p) for p in poses if p is not None]
        assert all(p is not None for p in parts)
        t = _f32([p[0] for p in parts if p is not None], "/camera/orbit", "the turntable's eye")
        q = np.array([p[1] for p in parts if p is not None])
        for k in range(1, len(q)):  # the shorter way round between keys
            if np.dot(q[k - 1], q[k]) < 0:
                q[k] = -q[k]
        inp = self.time_accessor(times)
        channels, samplers = [], []
        q32 = np.ascontiguousarray(q, dtype=np.float32)  # unit quaternions
        for path, values, kind in (("translation", t, gl.VEC3), ("rotation", q32, gl.VEC4)):
            samplers.append(
                gl.AnimationSampler(
                    input=inp, output=self.buf.accessor(values, kind), interpolation="LINEAR"
                )
            )
            channels.append(
                gl.AnimationChannel(
                    sampler=len(samplers) - 1,
                    target=gl.AnimationChannelTarget(node=node, path=path),
                )
            )
        self.doc.animations.append(
            gl.Animation(name="turntable", channels=channels, samplers=samplers)
        )

    def layer_node(self, i: int, node: GltfNode) -> dict[str, Any]:
        """A layer's own node (a projector: its pose, a camera of its frustum)."""
        name = f"layer{i}"
        _f32(lens_values(node.camera), f"/layers/{i}", "its frustum")
        self.doc.cameras.append(gl.Camera.from_dict({**node.camera, "name": name}))
        out = gl.Node(name=name, camera=len(self.doc.cameras) - 1)
        _node_trs(out, node.pose, f"/layers/{i}", "its node's pose")
        out.extras = {"texgen": {"layer": i, **node.extras}}
        return {"node": self.node(out), "layer": i, **node.extras}

    # ---- animation of the base texture ----------------------------------------------------

    def time_accessor(self, times: F64) -> int:
        """The accessor of these key times, written once for every animation that uses them."""
        key = times.tobytes()
        if key not in self.time_inputs:
            data = _f32(times, "/frames", "a frame time")
            self.time_inputs[key] = self.buf.accessor(data, gl.SCALAR, bounds=True)
        return self.time_inputs[key]

    def animate(self, base: _Base | None) -> None:
        if base is None or len(base.carrier.transforms) < 2:
            return
        times = self.keys
        if times is None:
            self.notes.append(
                f"layer {base.index} moves but its frame times do not increase as float32"
                " keys: not animated"
            )
            return
        keys = transform_keys(base.carrier.transforms)
        if not all(fits(v) for v in keys.values()):
            self.notes.append(
                f"layer {base.index}'s texture transform leaves float32 between keys: not animated"
            )
            return
        # the textureInfo carries the frame-0 transform (``{}`` when it is the identity);
        # an animated property left at its default there is not written (three.js would
        # take a written ``rotation`` for a static one)
        inp = self.time_accessor(times)
        channels, samplers = [], []
        for name, values in keys.items():
            kind = gl.SCALAR if values.ndim == 1 else gl.VEC2
            values = np.ascontiguousarray(values, dtype=np.float32)
            samplers.append(
                gl.AnimationSampler(
                    input=inp, output=self.buf.accessor(values, kind), interpolation="LINEAR"
                )
            )
            target = gl.AnimationChannelTarget(
                path="pointer", extensions={POINTER: {"pointer": f"{BASE_TEXTURE}/{name}"}}
            )
            channels.append(gl.AnimationChannel(sampler=len(samplers) - 1, target=target))
        self.extension(POINTER)
        self.doc.animations.append(
            gl.Animation(name=f"layer{base.index}", channels=channels, samplers=samplers)
        )

    # ---- the whole file -------------------------------------------------------------------

    def build(self) -> gl.GLTF2:
        scene = self.scene
        primitive = self.primitive()
        described, base = self.layers()
        exact, why = self.material(base)
        self.doc.meshes.append(gl.Mesh(name="mesh", primitives=[primitive]))
        self.camera()
        nodes = [self.layer_node(i, n) for i, n in self.pending_nodes]
        self.animate(base)
        times = scene.times()
        if self.doc.animations and self.keys is not None and times[0] < 0:
            self.notes.append(f"key times are the frame times minus {times[0]}")
        self.doc.extras = {
            "texgen": {
                "frames": len(times),
                "times": times,
                "output": {"width": scene.output.width, "height": scene.output.height},
                "base_color": list(scene.base_color),
                "layers": described,
                "base_color_texture": None if base is None else base.index,
                "exact_colour": exact and len(scene.layers) <= 1,
                "why_not_exact": why
                if why
                else (
                    "core glTF has one base colour texture: only the first layer glTF can"
                    " sample is in the material"
                    if len(scene.layers) > 1
                    else None
                ),
                "nodes": nodes,
                "notes": self.notes,
            }
        }
        if self.used:
            self.doc.extensionsUsed = list(self.used)
        self.buf.data.extend(b"\0" * (-len(self.buf.data) % 4))
        self.doc.buffers[0].byteLength = len(self.buf.data)
        return self.doc


def _vec(a: NDArray[Any]) -> str:
    kinds: dict[int, str] = {1: gl.SCALAR, 2: gl.VEC2, 3: gl.VEC3, 4: gl.VEC4}
    return kinds[int(a.shape[1])]


def write_glb(
    path: Path,
    scene: Scene,
    inputs: Inputs,
    coords: list[LayerCoords],
    bakes: dict[int, NDArray[np.float32]] | None = None,
) -> list[str]:
    """scene.glb from the scene, its loaded inputs and every layer's coordinates (frame 0 is
    read); ``bakes``: the job's bake images by layer (top row first), which carry a layer
    glTF cannot sample (a projector's) on TEXCOORD_0. Returns the notes it wrote to
    ``extras.texgen.notes``."""
    writer = _Writer(scene, inputs, coords, bakes)
    save(path, writer.build(), writer.buf.data)
    return writer.notes


def save(path: Path, doc: gl.GLTF2, blob: bytearray) -> None:
    """The GLB container (glTF 2.0 §4.4): a 12-byte header, the JSON chunk padded with
    spaces, the binary chunk (already 4-byte aligned), written without copying the blob."""
    text = doc.gltf_to_json(separators=(",", ":"), indent=None).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(blob)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(text), b"JSON"))
        f.write(text)
        f.write(struct.pack("<I4s", len(blob), b"BIN\0"))
        f.write(blob)


__all__ = ["GLB_FILE", "decompose", "texture_transform", "write_glb"]
