"""The float64 matrices of a scene, and the per-point inputs every effect reads.

``Env`` is made once per job (``make_env``); ``Surface`` is what an effect's coordinates are
computed on: the mesh's vertices (``Env.vertices``) for the export and the GL uniforms' twin,
or interpolated samples for the reference renderer. Conventions: ``renderer.transforms``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from renderer import texgen
from renderer import transforms as tf
from renderer.meshes import Mesh
from renderer.textures import Texture
from schemas.camera import TRS, LookAtCamera
from schemas.scene import Scene

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Surface:
    """Float64 inputs per point: the centred object-space position (n, 3) — the mesh centre
    is folded into ``Env.model_c`` —, the object-space normal (n, 3) and the uv (n, 2), or
    None where the mesh has none."""

    position: F64
    normal: F64
    uv: F64 | None

    @cached_property
    def position_h(self) -> F64:
        """``position`` with w = 1, (n, 4): made once for every layer that transforms it."""
        return texgen.homogeneous(self.position)

    def __len__(self) -> int:
        return len(self.position)


@dataclass(frozen=True)
class Env:
    """What every layer's math needs: the mesh, and float64 matrices. ``model_c`` is the
    model matrix with the mesh centre folded in (it maps the centred, uploaded positions)."""

    mesh: Mesh
    model: F64
    model_c: F64
    view: F64
    proj: F64
    textures: dict[str, Texture]

    @cached_property
    def centred(self) -> F64:
        """The positions as uploaded (centred), computed once per job."""
        return self.mesh.positions - self.mesh.center

    @cached_property
    def vertices(self) -> Surface:
        """The mesh's vertices as a ``Surface`` (the export's, per vertex)."""
        return Surface(self.centred, self.mesh.normals, self.mesh.uvs)

    @cached_property
    def modelview(self) -> F64:
        """View · model_c: centred object space → eye space."""
        return self.view @ self.model_c

    @cached_property
    def normal_eye(self) -> F64:
        """The normal matrix of view · model (object normals → eye space)."""
        return tf.normal_matrix(self.view @ self.model)

    @cached_property
    def mvp(self) -> F64:
        return self.proj @ self.view @ self.model_c

    def seen_from(self, view: F64) -> Env:
        """The same scene under another view matrix (a turntable's frame), sharing what does
        not depend on the view (the centred vertices)."""
        if view is self.view:
            return self
        env = replace(self, view=view)
        for name in ("centred", "vertices"):
            if name in self.__dict__:
                env.__dict__[name] = self.__dict__[name]
        return env


def view_matrix(scene: Scene, frame: int = 0) -> F64:
    """The camera's view matrix at ``frame`` (a turntable moves the eye)."""
    cam = scene.camera
    if isinstance(cam, LookAtCamera):
        return tf.look_at(cam.eye_at(frame), cam.target, cam.up)
    return np.array(cam.view)


def make_env(scene: Scene, mesh: Mesh, textures: dict[str, Texture]) -> Env:
    m = scene.model
    model = tf.trs(m.translate, m.rotate_deg, m.scale) if isinstance(m, TRS) else np.array(m)
    cam = scene.camera
    out = scene.output
    view = view_matrix(scene)
    if isinstance(cam, LookAtCamera):
        aspect = cam.aspect or out.width / out.height
        proj = tf.perspective(cam.fov_y_deg, aspect, cam.near, cam.far)
    else:
        proj = np.array(cam.projection)
    model_c = model @ tf.translate(mesh.center)
    return Env(mesh, model, model_c, view, proj, textures)
