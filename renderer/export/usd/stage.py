"""The usd's stage and mesh (DESIGN §26): stage metadata (``upAxis`` Y, ``metersPerUnit`` 1,
the default prim, ``timeCodesPerSecond`` = the frames' rate, the frame range), each frame's
time code, and the mesh as loaded — points, triangles, normals, extent, the model matrix as
its transform — with ``primvars:st`` = the mesh uvs (USD's st has t up, as GL: no flip) and
the primvars layers add to it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from renderer.export.gltf_math import fits
from renderer.meshes import Mesh
from schemas import SceneError

if TYPE_CHECKING:
    from schemas.scene import Scene

F64 = NDArray[np.float64]

ROOT = "/Texgen"
"""The default prim: everything the file holds is under it (USD's encapsulation rules)."""
MESH = f"{ROOT}/Mesh"

Frames = tuple[list[float], list[F64]] | None
"""A primvar's values at each frame: (time codes, values), or None where it does not change."""


def f32(values: ArrayLike, pointer: str, what: str) -> NDArray[np.float32]:
    """``values`` as float32 (what USD's point, texCoord and float attributes hold), or a
    SceneError at ``pointer`` where float32 cannot hold them."""
    v = np.asarray(values, dtype=np.float64)
    if not fits(v):
        raise SceneError.at(pointer, f"{what} is beyond float32, which USD stores here")
    return np.ascontiguousarray(v, dtype=np.float32)


def time_codes(scene: Scene) -> tuple[list[float], bool]:
    """Each frame's time code: its time × ``timeCodesPerSecond`` (the scene's fps) where the
    frame times increase strictly, else the frame index (a turntable rendered at one time
    keys frame k at k / fps, as the glb does); and whether they are the times."""
    fps = scene.fps()
    times = np.asarray(scene.times(), dtype=np.float64)
    codes = times * fps
    if len(codes) > 1 and not (np.all(np.diff(codes) > 0) and np.all(np.isfinite(codes))):
        return [float(k) for k in range(len(codes))], False
    if not np.all(np.isfinite(codes)):
        return [0.0], False
    return [float(c) for c in codes], True


def new_stage(path: str, scene: Scene, codes: list[float]) -> tuple[Usd.Stage, Usd.Prim]:
    """A new stage at ``path`` with Texgen's conventions as its metadata, and its root."""
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, ROOT).GetPrim()
    root.SetKind("component")
    stage.SetDefaultPrim(root)
    fps = scene.fps()
    stage.SetTimeCodesPerSecond(fps)
    stage.SetFramesPerSecond(fps)
    stage.SetStartTimeCode(min(codes))
    stage.SetEndTimeCode(max(codes))
    return stage, root


def matrix4d(m: F64) -> Gf.Matrix4d:
    """A Texgen 4×4 (column vectors, translation in the last column) as USD's Gf.Matrix4d
    (row vectors: the transpose)."""
    return Gf.Matrix4d(*(float(v) for v in np.asarray(m, dtype=np.float64).T.reshape(-1)))


def set_transform(
    xformable: UsdGeom.Xformable,
    poses: list[F64],
    codes: list[float],
    pointer: str,
) -> None:
    """One ``xformOp:transform``: frame 0's pose as its default and, where it moves, one time
    sample per frame."""
    for p in poses:
        f32(p, pointer, "a pose")
    op = xformable.AddTransformOp()
    op.Set(matrix4d(poses[0]))
    if len(poses) > 1:
        for code, pose in zip(codes, poses, strict=True):
            op.Set(matrix4d(pose), Usd.TimeCode(code))


class MeshPrim:
    """The mesh of ``scene`` at ``/Texgen/Mesh`` (its transform = the model matrix), and the
    primvars layers add to it."""

    def __init__(self, stage: Usd.Stage, mesh: Mesh, model: F64, notes: list[str]) -> None:
        prim = UsdGeom.Mesh.Define(stage, MESH)
        self.mesh, self.prim = mesh, prim
        points = f32(mesh.positions, "/mesh", "a vertex position")
        prim.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
        prim.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(mesh.indices), 3)))
        indices = np.ascontiguousarray(mesh.indices.reshape(-1), dtype=np.int32)
        prim.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(indices))
        normals = np.ascontiguousarray(mesh.normals, dtype=np.float32)
        prim.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(normals))
        prim.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        zero = int(np.sum(~(np.linalg.norm(normals, axis=1) > 0.5)))
        if zero:
            notes.append(f"{zero} vertices have no normal: normals (0, 0, 0) there, as in Texgen")
        lo, hi = points.min(axis=0), points.max(axis=0)
        prim.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
        prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        prim.CreateDoubleSidedAttr(True)  # Texgen draws both faces
        set_transform(prim, [model], [0.0], "/model")
        self.api = UsdGeom.PrimvarsAPI(prim)
        self.primvars: dict[str, str] = {}  # name → what it holds
        if mesh.uvs is not None:
            self.texcoord("st", mesh.uvs, "/mesh/uvs", "the mesh uvs")

    def texcoord(self, name: str, uv: F64, pointer: str, what: str, frames: Frames = None) -> str:
        """A per-vertex texCoord2f[] primvar ``name`` (``frames``: its values at each time
        code, where they change from frame to frame); its name."""
        type_name = Sdf.ValueTypeNames.TexCoord2fArray
        return self._primvar(name, type_name, Vt.Vec2fArray, uv, pointer, what, frames)

    def raw(self, name: str, values: F64, pointer: str, what: str, frames: Frames = None) -> str:
        """A per-vertex float{C}[] primvar of ``values`` (n, C) a viewer does not sample."""
        kind: dict[int, tuple[Any, Any]] = {
            3: (Sdf.ValueTypeNames.Float3Array, Vt.Vec3fArray),
            4: (Sdf.ValueTypeNames.Float4Array, Vt.Vec4fArray),
        }
        type_name, array = kind[values.shape[1]]
        return self._primvar(name, type_name, array, values, pointer, what, frames)

    def _primvar(
        self, name: str, type_name: Any, array: Any, values: F64, pointer: str, what: str,
        frames: Frames,
    ) -> str:  # fmt: skip
        """Frame 0's values as the default and, with ``frames``, a time sample per frame."""
        pv = self.api.CreatePrimvar(name, type_name, UsdGeom.Tokens.vertex)
        pv.Set(array.FromNumpy(f32(values, pointer, "a coordinate")))
        if frames is not None:
            for code, v in zip(*frames, strict=True):
                pv.Set(array.FromNumpy(f32(v, pointer, "a coordinate")), Usd.TimeCode(code))
        self.primvars[name] = what
        return name
