"""What the scene-file writers (glb, usd) read of a scene's loaded inputs
(``renderer.inputs.Inputs``), stated once."""

from __future__ import annotations

from typing import Protocol

from renderer.env import Env
from renderer.meshes import Mesh
from renderer.textures import Texture


class Loaded(Protocol):
    """The mesh, the textures and frame 0's matrices (what ``write_glb`` reads)."""

    @property
    def mesh(self) -> Mesh: ...
    @property
    def textures(self) -> dict[str, Texture]: ...
    @property
    def env(self) -> Env: ...


class TimedLoaded(Loaded, Protocol):
    """And each frame's matrices (``write_usd`` keys a turntable's camera per frame)."""

    def env_at(self, frame: int) -> Env: ...
