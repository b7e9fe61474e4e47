"""The glb's cameras: the scene's camera as a camera node (a turntable as its node's
animation), and a layer's own node where its effect has one (a projector: its pose and a
camera of its frustum, ``layer<i>``)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import pygltflib as gl

from renderer import transforms as tf
from renderer.effects.base import GltfNode
from renderer.env import Env
from renderer.export.glb.accessors import Document, f32
from renderer.export.glb.animation import Animations
from renderer.export.glb.materials import node_trs
from renderer.export.gltf_math import camera_of_projection, fits, lens_values
from schemas.camera import LookAtCamera

if TYPE_CHECKING:
    from schemas.scene import Scene


def camera(d: Document, scene: Scene, env: Env, animations: Animations) -> None:
    """The camera node (none, with a note, where the matrices are not a glTF camera)."""
    out = scene.output
    cam: dict[str, Any] | None
    if isinstance(scene.camera, LookAtCamera):  # the scene's own numbers, not re-derived
        c = scene.camera
        aspect = c.aspect or out.width / out.height
        lens = {"yfov": math.radians(c.fov_y_deg), "aspectRatio": aspect,
                "znear": c.near, "zfar": c.far}  # fmt: skip
        cam = {"type": "perspective", "perspective": lens}
        f32(lens_values(cam), "/camera", "the camera's lens")
    else:
        cam = camera_of_projection(env.proj)
        if cam is not None and not fits(lens_values(cam)):
            cam = None  # derived from the matrix: no camera rather than none of the rest
    node = gl.Node(name="camera")
    world = tf.inverse_affine(env.view)
    if cam is None or world is None or not node_trs(node, world, "/camera", "the camera's pose"):
        d.notes.append("the camera's matrices are not a glTF camera: no camera node")
        return
    d.doc.cameras.append(gl.Camera.from_dict({**cam, "name": "camera"}))
    node.camera = len(d.doc.cameras) - 1
    index = d.node(node)
    orbit = scene.orbit()
    if orbit is not None and orbit.frames > 1:
        animations.orbit(index)


def layer_node(d: Document, i: int, node: GltfNode) -> dict[str, Any]:
    """A layer's own node (a projector: its pose, a camera of its frustum); its description
    for ``extras.texgen.nodes``."""
    name = f"layer{i}"
    f32(lens_values(node.camera), f"/layers/{i}", "its frustum")
    d.doc.cameras.append(gl.Camera.from_dict({**node.camera, "name": name}))
    out = gl.Node(name=name, camera=len(d.doc.cameras) - 1)
    node_trs(out, node.pose, f"/layers/{i}", "its node's pose")
    out.extras = {"texgen": {"layer": i, **node.extras}}
    return {"node": d.node(out), "layer": i, **node.extras}
