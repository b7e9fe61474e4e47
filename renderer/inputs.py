"""A scene's inputs, loaded and checked: the mesh, the textures its layers use, its matrices.
What is known only once bytes are decoded (a mesh's uvs, an image's size, the export's size)
is checked here, before any GL work."""

from __future__ import annotations

from dataclasses import dataclass

from renderer.assets import AssetLookup, no_assets
from renderer.effects.registry import effect_of
from renderer.env import Env, make_env, view_matrix
from renderer.export.coords import export_bytes, usd_bytes
from renderer.meshes import Mesh, load_mesh
from renderer.textures import Texture, load_texture, load_textures
from schemas import DEFAULT_LIMITS, Limits, Scene, SceneError
from schemas.errors import escape
from schemas.mesh import BuiltinMesh, InlineMesh
from schemas.output import USD_FORMATS
from schemas.texture import AssetTexture, CubeFaces, DataTexture, SphereMapFrom


@dataclass(frozen=True)
class Inputs:
    """What a scene's layers need, loaded: the mesh and only the textures layers use."""

    mesh: Mesh
    textures: dict[str, Texture]
    env: Env
    scene: Scene

    def env_at(self, frame: int) -> Env:
        """The matrices of frame ``frame``: ``env`` unless the camera orbits."""
        if frame == 0 or self.scene.orbit() is None:
            return self.env
        return self.env.seen_from(view_matrix(self.scene, frame))


def check_uvs(scene: Scene, mesh: Mesh) -> None:
    """A layer that reads uvs, or a bake, needs a mesh that has them (known once a file is
    loaded; ``mesh.uvs: "generate"`` has unwrapped one that had none)."""
    for i, layer in enumerate(scene.layers):
        if "uv" in effect_of(layer).reads(layer) and mesh.uvs is None:
            raise SceneError.at("/mesh/uvs", f"layer {i} reads uvs but the mesh has none")
    if scene.output.bake and mesh.uvs is None:
        raise SceneError.at(
            "/mesh/uvs",
            "output.bake needs mesh uvs and the mesh has none: set mesh.uvs to 'generate'"
            " to unwrap it with xatlas",
        )


def load_inputs(
    scene: Scene, limits: Limits = DEFAULT_LIMITS, assets: AssetLookup = no_assets
) -> Inputs:
    mesh = load_mesh(scene.mesh, limits, assets)
    check_uvs(scene, mesh)
    used = {layer.texture for layer in scene.layers}
    textures = load_textures(dict(scene.textures), used, limits, assets)
    return Inputs(mesh, textures, make_env(scene, mesh, textures), scene)


def check_inputs(
    scene: Scene, limits: Limits = DEFAULT_LIMITS, assets: AssetLookup = no_assets
) -> None:
    """Decode every byte a scene carries or names — a mesh file, each image, inline or an
    asset — and check what is known only then (the mesh has uvs a layer reads, an image's
    size), without rendering: the service does this before it accepts a job, so a request
    whose bytes are bad is answered 422, not accepted and failed later. Raises
    ``SceneError`` with the pointer of the bad bytes."""
    if not isinstance(scene.mesh, BuiltinMesh | InlineMesh):
        if scene.mesh.uvs is None:
            check_uvs(scene, load_mesh(scene.mesh, limits, assets))
        else:  # "generate": the bytes are checked here, the unwrapping is the worker's
            load_mesh(scene.mesh.model_copy(update={"uvs": None}), limits, assets)
    for name, spec in scene.textures.items():
        ptr = f"/textures/{escape(name)}"
        if isinstance(spec, SphereMapFrom):
            spec, ptr = spec.sphere_map_from, ptr + "/sphere_map_from"
        if isinstance(spec, DataTexture | AssetTexture):
            load_texture(spec, ptr, limits, assets)
        elif isinstance(spec, CubeFaces):  # the faces' sizes (a conversion's work waits)
            load_textures(dict(scene.textures), {name}, limits, assets)


def check_export(scene: Scene, vertices: int, limits: Limits) -> None:
    """The coordinate export and a usdz / usda within ``texcoords_bytes``, refused before any
    work where they would not be."""
    if any(f in USD_FORMATS for f in scene.output.formats):
        size = usd_bytes(
            vertices, list(scene.layers), len(scene.times()), scene.orbit() is not None
        )
        if size > limits.texcoords_bytes:
            raise SceneError.at(
                "/output/formats",
                f"the usd would hold about {size} bytes of coordinates, over the limit of"
                f" {limits.texcoords_bytes}",
            )
    if scene.output.texcoords == "none":
        return
    size = export_bytes(
        vertices,
        list(scene.layers),
        len(scene.times()),
        scene.knobs().coords_precision,
        orbit=scene.orbit() is not None,
    )
    if size > limits.texcoords_bytes:
        raise SceneError.at(
            "/output/texcoords",
            f"the export would hold {size} bytes, over the limit of {limits.texcoords_bytes}",
        )
