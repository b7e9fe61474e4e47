"""scene.glb (DESIGN §15): the mesh as loaded, each layer as glTF can carry it, the camera.

- One primitive in the coordinate export's vertex order: POSITION, NORMAL, TEXCOORD_0 = the
  mesh uvs (glTF orientation, v = 1 − t), indices (``meshes``, over ``accessors``).
- Each layer as its effect says (``Effect.gltf``): a uv set glTF samples — the mesh's own, or
  a baked TEXCOORD_k — with its texture matrix as ``KHR_texture_transform`` (from F · A · F,
  F = [[1, 0, 0], [0, −1, 1], [0, 0, 1]]) and, when it moves, ``KHR_animation_pointer``
  channels over the frame times (``animation``); or a raw application-specific attribute
  (``_TEXGEN_STRQ_i`` for a projector's (s, t, r, q)).
- One ``KHR_materials_unlit`` material (Texgen shades unlit): ``base_color`` and the first
  layer glTF can sample as baseColorTexture (core glTF has one base colour texture); every
  layer's texture is in the file, and every layer is described in ``extras.texgen.layers``
  (``materials``).
- The camera as a camera node (a turntable as its node's animation); a layer's own node where
  its effect has one (a projector: its pose, a camera of its frustum; ``layer<i>``), described
  in ``extras.texgen.nodes`` (``cameras``).

This module joins the parts: the layers (which part each goes to), the extras, the file.
Written with pygltflib. Every glb the tests write passes the Khronos glTF-Validator with no
error and no warning (``tests/gltf``)."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pygltflib as gl
from numpy.typing import NDArray

from renderer.effects.base import GltfCarrier, GltfNode
from renderer.effects.registry import effect_of
from renderer.export.coords import LayerCoords
from renderer.export.glb.accessors import Document
from renderer.export.glb.animation import Animations
from renderer.export.glb.cameras import camera, layer_node
from renderer.export.glb.materials import TRANSFORM, Base, Materials, texture_transform
from renderer.export.glb.meshes import MeshPart
from renderer.export.gltf_math import decompose
from renderer.export.loaded import Loaded

if TYPE_CHECKING:
    from schemas.scene import Scene


class _Writer:
    def __init__(
        self,
        scene: Scene,
        inputs: Loaded,
        coords: list[LayerCoords],
        bakes: dict[int, NDArray[np.float32]] | None = None,
    ) -> None:
        self.scene, self.inputs = scene, inputs
        self.bakes = bakes or {}
        self.frame0 = {lc.index: np.asarray(lc.coords[0], dtype=np.float64) for lc in coords}
        self.d = Document()
        self.materials = Materials(self.d, inputs.textures)
        self.animations = Animations(self.d, scene)
        self.pending_nodes: list[tuple[int, GltfNode]] = []  # added after the scene's camera

    @property
    def notes(self) -> list[str]:
        return self.d.notes

    def layers(self, mesh: MeshPart) -> tuple[list[dict[str, Any]], Base | None]:
        """Each layer's carrier written; its description for extras; the baseColorTexture."""
        times = self.scene.times()
        described, base = [], None
        for i, layer in enumerate(self.scene.layers):
            effect = effect_of(layer)
            carrier: GltfCarrier = effect.gltf(layer, self.inputs.env, self.frame0[i], times)
            texture, alpha = self.materials.texture(layer)
            gltf: dict[str, Any] = {"texture": texture}
            pointer = f"/layers/{i}"
            if carrier.kind == "uv":
                k = 0 if carrier.uv is None else mesh.uv_set(carrier.uv, pointer)
                gltf["texCoord"] = k
                transform = None
                if carrier.transforms:
                    transform = texture_transform(carrier.transforms[0], pointer)
                    gltf[TRANSFORM] = transform
                if len(carrier.transforms) > 1:
                    gltf["keys"] = len(carrier.transforms)
                if base is None:
                    base = Base(i, layer, texture, k, carrier, transform, alpha)
                    gltf["as"] = "baseColorTexture"
                else:
                    gltf["as"] = f"TEXCOORD_{k}"
            else:
                name = f"_TEXGEN_{carrier.attribute}_{i}"
                assert carrier.uv is not None
                mesh.attribute(name, carrier.uv, pointer)
                gltf["as"] = name
                if i in self.bakes and mesh.sets:  # its bake, sampled on the mesh's uvs
                    baked, alpha = self.materials.bake_texture(i, self.bakes[i])
                    gltf["bake"] = {"texture": baked, "texCoord": 0}
                    if base is None:
                        bake = GltfCarrier("uv", note="its bake (output.bake) on TEXCOORD_0")
                        base = Base(i, layer, baked, 0, bake, None, alpha, baked=True)
                        gltf["bake"]["as"] = "baseColorTexture"
            if carrier.note:
                gltf["note"] = carrier.note
            if carrier.node is not None:
                self.pending_nodes.append((i, carrier.node))
            described.append({"index": i, **layer.model_dump(mode="json"), "gltf": gltf})
        return described, base

    def build(self) -> gl.GLTF2:
        scene, d = self.scene, self.d
        mesh = MeshPart(d, self.inputs.mesh, self.inputs.env.model)
        described, base = self.layers(mesh)
        exact, why = self.materials.material(scene, base)
        d.doc.meshes.append(gl.Mesh(name="mesh", primitives=[mesh.primitive]))
        camera(d, scene, self.inputs.env, self.animations)
        nodes = [layer_node(d, i, n) for i, n in self.pending_nodes]
        self.animations.base_texture(base)
        times = scene.times()
        if d.doc.animations and self.animations.keys is not None and times[0] < 0:
            d.notes.append(f"key times are the frame times minus {times[0]}")
        d.doc.extras = {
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
                "notes": d.notes,
            }
        }
        if d.used:
            d.doc.extensionsUsed = list(d.used)
        d.buf.close()
        return d.doc


def write_glb(
    path: Path,
    scene: Scene,
    inputs: Loaded,
    coords: list[LayerCoords],
    bakes: dict[int, NDArray[np.float32]] | None = None,
) -> list[str]:
    """scene.glb from the scene, its loaded inputs and every layer's coordinates (frame 0 is
    read); ``bakes``: the job's bake images by layer (top row first), which carry a layer
    glTF cannot sample (a projector's) on TEXCOORD_0. Returns the notes it wrote to
    ``extras.texgen.notes``."""
    writer = _Writer(scene, inputs, coords, bakes)
    save(path, writer.build(), writer.d.buf.data)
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


__all__ = ["Loaded", "decompose", "texture_transform", "write_glb"]
