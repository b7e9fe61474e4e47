"""scene.usdz / scene.usda (DESIGN §26): the mesh as loaded, each layer as USD can carry it,
the camera, the projectors and the environment, written with usd-core (pxr).

- The stage's metadata, the frames' time codes and the mesh (``stage``): points in the
  coordinate export's vertex order, ``primvars:st`` = the mesh uvs (t up, as GL).
- Each layer as its effect says (``Effect.gltf``, the carrier the glb writes too): a uv set —
  the mesh's ``st`` or a baked ``st_i`` — read by a ``UsdPrimvarReader_float2``, through a
  ``UsdTransform2d`` of its texture matrix (default values = frame 0's, time samples at the
  frame times where it moves; ``animation``) into a ``UsdUVTexture`` (``materials``); or raw
  primvars a viewer does not sample (``texgen_strq_i``, ``texgen_dir_i``). The first layer a
  viewer can sample drives the ``UsdPreviewSurface``'s ``emissiveColor``.
- A layer whose coordinates follow a turntable's camera (a sphere map, an eye-space source,
  an environment) has its primvar time-sampled per frame (frame 0's as the default).
- The camera, projectors as camera prims, an equirect environment as a DomeLight
  (``cameras``); the notes as ``customData["texgen"]`` on the default prim (``notes``).

A ``.usdz`` is a zip (stored, 64-byte aligned: ``Sdf.ZipFileWriter``) of ``scene.usdc`` and
``textures/*.png``; a ``.usda`` is text with its textures in ``textures/`` beside it."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from pxr import Sdf

from renderer.effects.base import GltfCarrier
from renderer.effects.registry import effect_of
from renderer.export.coords import LayerCoords
from renderer.export.loaded import TimedLoaded as Loaded
from renderer.export.usd.animation import transform_keys
from renderer.export.usd.cameras import camera, dome, projector
from renderer.export.usd.materials import Materials, Sampled, Textures
from renderer.export.usd.notes import Notes
from renderer.export.usd.stage import Frames, MeshPrim, new_stage, time_codes
from schemas.layers import LayerBase

if TYPE_CHECKING:
    from schemas.scene import Scene


RAW = {"STRQ": "texgen_strq", "DIR": "texgen_dir"}
"""A raw carrier's attribute → its primvar's name (``<name>_<i>``)."""


class _Writer:
    def __init__(
        self,
        scene: Scene,
        inputs: Loaded,
        coords: list[LayerCoords],
        bakes: dict[int, NDArray[np.float32]] | None,
    ) -> None:
        self.scene, self.inputs = scene, inputs
        self.bakes = bakes or {}
        self.frame0 = {lc.index: np.asarray(lc.coords[0], dtype=np.float64) for lc in coords}
        self.codes, self.codes_are_times = time_codes(scene)
        self.notes = Notes()
        self.textures = Textures(inputs.textures)

    def build(self, root_layer: Path) -> None:
        scene, env = self.scene, self.inputs.env
        stage, root = new_stage(str(root_layer), scene, self.codes)
        mesh = MeshPrim(stage, self.inputs.mesh, env.model, self.notes.notes)
        materials = Materials(stage, self.textures)
        base: Sampled | None = None
        for i, layer in enumerate(scene.layers):
            sampled = self.layer(i, layer, mesh, materials)
            if base is None:
                base = sampled
        camera(stage, scene, env, self.codes, self.notes.notes)
        exact, why = materials.surface(scene, base, len(scene.layers))
        emissive = None if base is None else base.index
        self.notes.write(root, scene, self.codes, self.codes_are_times, emissive, exact, why)
        stage.GetRootLayer().Save()

    def layer(
        self, i: int, layer: LayerBase, mesh: MeshPrim, materials: Materials
    ) -> Sampled | None:
        """Layer i as its carrier says; its texture node where a viewer can sample it."""
        effect = effect_of(layer)
        carrier: GltfCarrier = effect.gltf(
            layer, self.inputs.env, self.frame0[i], self.scene.times()
        )
        frames = self.frames(layer, carrier)
        travels: dict[str, Any] = {"note": carrier.note}
        sampled: Sampled | None
        if carrier.kind == "uv":
            sampled = self.sampled(i, layer, carrier, frames, mesh, materials, travels)
        else:
            sampled = self.raw(i, layer, carrier, frames, mesh, materials, travels)
        if sampled is not None and "border" in effect.address(layer):
            if any(c != 0 for c in layer.border_color[:3]):
                self.notes.notes.append(
                    f"layer {i}'s border colour {list(layer.border_color)} is black in USD"
                    " (wrap black)"
                )
        self.notes.layer(i, layer.model_dump(mode="json"), **travels)
        return sampled

    def sampled(
        self, i: int, layer: LayerBase, carrier: GltfCarrier, frames: Frames, mesh: MeshPrim,
        materials: Materials, travels: dict[str, Any],
    ) -> Sampled:  # fmt: skip
        """A layer on a uv set — the mesh's ``st`` or its own ``st_i`` — through its
        transform into its texture node."""
        primvar = "st"
        if carrier.uv is not None:
            what = f"layer {i}'s set"
            primvar = mesh.texcoord(f"st_{i}", carrier.uv, f"/layers/{i}", what, frames)
        keys = transform_keys(carrier.transforms, self.codes) if carrier.transforms else None
        address = effect_of(layer).address(layer)
        sampled, animated = materials.network(i, layer, address, primvar, keys, self.codes)
        travels.update(primvar=f"primvars:{primvar}", texture=str(sampled.texture.GetPath()))
        if animated:
            travels["animated"] = animated
        if frames is not None:
            travels["per_frame"] = f"primvars:{primvar} has a time sample per frame"
        return sampled

    def raw(
        self, i: int, layer: LayerBase, carrier: GltfCarrier, frames: Frames, mesh: MeshPrim,
        materials: Materials, travels: dict[str, Any],
    ) -> Sampled | None:  # fmt: skip
        """A layer a viewer cannot sample: its raw primvar, its prim (a projector's camera, an
        equirect environment's dome), and its bake on the mesh's uvs where it has one."""
        assert carrier.uv is not None
        name = f"{RAW[carrier.attribute]}_{i}"
        mesh.raw(name, carrier.uv, f"/layers/{i}", f"layer {i}'s {carrier.attribute}", frames)
        travels["primvar"] = f"primvars:{name}"
        if carrier.node is not None:
            rel, _ = self.textures.path(layer.texture)
            travels["prim"] = projector(materials.stage, i, carrier.node, rel)
        if carrier.dome is not None:
            rel, _ = self.textures.path(layer.texture)
            travels["prim"] = dome(materials.stage, i, carrier.dome, rel)
        if i not in self.bakes or "st" not in mesh.primvars:
            return None
        sampled, _ = materials.network(
            i, layer, ("edge", "edge"), "st", None, self.codes, bake=self.bakes[i]
        )
        travels["bake"] = str(sampled.texture.GetPath())
        return sampled

    def frames(self, layer: LayerBase, carrier: GltfCarrier) -> Frames:
        """The carrier's values at each frame's time code where they change with a turntable's
        camera (a view-dependent layer: a sphere map, an eye-space source, an environment);
        None where they do not (frame 0's values, the default, hold for every frame)."""
        effect, times = effect_of(layer), self.scene.times()
        if carrier.uv is None or self.scene.orbit() is None or not effect.view_dependent(layer):
            return None
        values = [carrier.uv]
        for k in range(1, len(times)):
            at = self.inputs.env_at(k)
            coords, _ = effect.coords(layer, at, at.vertices, times[k])
            uv = effect.gltf(layer, at, coords, times).uv
            assert uv is not None
            values.append(uv)
        if all(np.array_equal(v, values[0]) for v in values[1:]):
            return None
        return self.codes, values

    def write_textures(self, folder: Path) -> list[Path]:
        out = []
        for rel, data in self.textures.files.items():
            path = folder / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
            out.append(path)
        return out


def write_usd(
    path: Path,
    scene: Scene,
    inputs: Loaded,
    coords: list[LayerCoords],
    bakes: dict[int, NDArray[np.float32]] | None = None,
) -> list[str]:
    """``path`` (``.usdz`` or ``.usda``) from the scene, its loaded inputs and every layer's
    coordinates (frame 0 is read); ``bakes``: the job's bake images by layer (top row first),
    which carry a projector on the mesh's uvs. Returns the notes written to customData."""
    writer = _Writer(scene, inputs, coords, bakes)
    # built in a folder of its own: a layer of the same name may be open in this process
    # (USD's layer registry refuses to create it again), and a half-written file never
    # stands at ``path``
    with tempfile.TemporaryDirectory() as tmp:
        usda = path.suffix == ".usda"
        root = Path(tmp) / ("scene.usda" if usda else "scene.usdc")
        writer.build(root)
        files = writer.write_textures(Path(tmp))
        if usda:
            for f in files:
                target = path.parent / f.relative_to(tmp)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(f, target)
            _replace(path, lambda partial: _copy(root, partial))
            return writer.notes.notes

        def package(partial: Path) -> None:
            zipped = Sdf.ZipFileWriter.CreateNew(str(partial))
            zipped.AddFile(str(root), root.name)  # the root layer first (the usdz rule)
            for f in files:
                zipped.AddFile(str(f), f.relative_to(tmp).as_posix())
            zipped.Save()

        _replace(path, package)
    return writer.notes.notes


def _copy(source: Path, target: Path) -> None:
    shutil.copyfile(source, target)


def _replace(path: Path, write: Callable[[Path], None]) -> None:
    """``write`` a file beside ``path``, then rename it over ``path`` (a reader that has the
    old file open, or maps it, keeps reading the old one)."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        write(partial)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


__all__ = ["Loaded", "write_usd"]
