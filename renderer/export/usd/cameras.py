"""The usd's cameras and lights (DESIGN §26): the scene's camera (focal length and apertures
from the field of view, the clipping range; a turntable as time samples of its transform),
each projector as a camera prim at its pose with its frustum and ``texgen:`` attributes,
an equirect environment as a latlong ``DomeLight``.

USD's camera looks down −Z of its own space with +Y up, as Texgen's; its lens is in tenths
of a scene unit: for a perspective camera only the ratio matters (vertical aperture 24,
focal length 12 / tan(fov / 2)), for an orthographic one the apertures are the view's size."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from pxr import Gf, Sdf, UsdGeom, UsdLux

from renderer import transforms as tf
from renderer.effects.base import GltfNode
from renderer.env import Env, view_matrix
from renderer.export.gltf_math import camera_of_projection
from renderer.export.usd.stage import ROOT, f32, set_transform
from schemas.camera import LookAtCamera

if TYPE_CHECKING:
    from pxr import Usd

    from schemas.scene import Scene

F64 = NDArray[np.float64]

CAMERA = f"{ROOT}/Camera"
APERTURE = 24.0  # a perspective camera's vertical aperture (only fov and aspect matter)
TENTHS = 10.0  # USD's apertures are in tenths of a scene unit


def lens(cam: UsdGeom.Camera, glcam: dict[str, Any], pointer: str, what: str = "the lens") -> None:
    """Focal length, apertures and clipping range of a glTF-style camera object (``{"type":
    "perspective", "perspective": {yfov, aspectRatio, znear, zfar}}`` or orthographic's
    ``{xmag, ymag, …}``, half-extents)."""
    kind = glcam["type"]
    p = glcam[kind]
    if kind == "perspective":
        aspect = float(p["aspectRatio"])
        focal = (APERTURE / 2.0) / math.tan(float(p["yfov"]) / 2.0)
        values = [focal, APERTURE * aspect, APERTURE]
        cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    else:
        values = [APERTURE, 2.0 * TENTHS * float(p["xmag"]), 2.0 * TENTHS * float(p["ymag"])]
        cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    near, far = float(p["znear"]), float(p["zfar"])
    f32([*values, near, far], pointer, what)
    focal, horizontal, vertical = values
    cam.CreateFocalLengthAttr(focal)
    cam.CreateHorizontalApertureAttr(horizontal)
    cam.CreateVerticalApertureAttr(vertical)
    cam.CreateClippingRangeAttr(Gf.Vec2f(near, far))


def camera(stage: Usd.Stage, scene: Scene, env: Env, codes: list[float], notes: list[str]) -> None:
    """The scene's camera at ``/Texgen/Camera`` (none, with a note, where its matrices are not
    a USD camera)."""
    glcam: dict[str, Any] | None
    if isinstance(scene.camera, LookAtCamera):  # the scene's own numbers, not re-derived
        c = scene.camera
        aspect = c.aspect or scene.output.width / scene.output.height
        glcam = {"type": "perspective", "perspective": {
            "yfov": math.radians(c.fov_y_deg), "aspectRatio": aspect,
            "znear": c.near, "zfar": c.far}}  # fmt: skip
    else:
        glcam = camera_of_projection(env.proj)
    world = tf.inverse_affine(env.view)
    if glcam is None or world is None:
        notes.append("the camera's matrices are not a USD camera (off-centre or singular): none")
        return
    cam = UsdGeom.Camera.Define(stage, CAMERA)
    lens(cam, glcam, "/camera", "the camera's lens")
    poses = [world]
    orbit = scene.orbit()
    if orbit is not None and orbit.frames > 1:
        poses = []
        for k in range(len(scene.times())):
            pose = tf.inverse_affine(view_matrix(scene, k))
            assert pose is not None  # a turntable's look-at views are rigid
            poses.append(pose)
    set_transform(cam, poses, codes, "/camera")


def projector(stage: Usd.Stage, i: int, node: GltfNode, texture: str) -> str:
    """Layer i's projector as a camera prim ``/Texgen/Projectors/layer<i>``: its pose, its
    frustum (aperture aspect = the frustum's, clipping = near / far), ``texgen:`` attributes
    and its texture; the prim's path."""
    path = f"{ROOT}/Projectors/layer{i}"
    cam = UsdGeom.Camera.Define(stage, path)
    pointer = f"/layers/{i}"
    lens(cam, node.camera, pointer, "its frustum")
    set_transform(cam, [node.pose], [0.0], pointer)
    prim = cam.GetPrim()
    frustum = node.extras
    names = Sdf.ValueTypeNames
    fov = float(frustum["fov_y_deg"])
    for name, type_name, value in (
        ("fov_y_deg", names.Double, fov),
        ("aspect", names.Double, float(frustum["aspect"])),
        ("near", names.Double, float(frustum["near"])),
        ("far", names.Double, float(frustum["far"])),
        ("height", names.Double, float(frustum["height"])),
        ("orthographic", names.Bool, frustum["projection"] == "orthographic"),
        ("layer", names.Int, i),
        ("texture", names.Asset, Sdf.AssetPath(texture)),
    ):
        prim.CreateAttribute(f"texgen:{name}", type_name, custom=True).Set(value)
    return path


def dome(stage: Usd.Stage, i: int, rotate_y_deg: float, texture: str) -> str:
    """Layer i's equirect environment as a latlong DomeLight ``/Texgen/Lights/layer<i>``.

    OpenEXR's latlong (USD's dome) puts +Z at the image's centre and +X at a quarter;
    Texgen's equirect puts −Z at the centre (s = 0.5 + atan2(x, −z)/2π): the same map turned
    by 180° about +Y. With the layer's own turn θ (d_env = R_y(−θ) · d) the dome turns by
    θ + 180°."""
    path = f"{ROOT}/Lights/layer{i}"
    light = UsdLux.DomeLight.Define(stage, path)
    light.CreateTextureFileAttr(Sdf.AssetPath(texture))
    light.CreateTextureFormatAttr(UsdLux.Tokens.latlong)
    angle = math.fmod(rotate_y_deg + 180.0, 360.0)
    UsdGeom.Xformable(light).AddRotateYOp().Set(angle)
    light.GetPrim().CreateAttribute("texgen:layer", Sdf.ValueTypeNames.Int, custom=True).Set(i)
    return path
