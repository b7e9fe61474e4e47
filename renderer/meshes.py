"""Meshes: builtin shapes, inline arrays and files (through trimesh), as float64 arrays.

Files are loaded with ``process=False``: no merging, no reordering, so the returned vertex
array is exactly the one the texture coordinates align to (an OBJ vertex per distinct v/vt/vn
triple; vertices no face references may be dropped by trimesh, as the assets README notes).
"""

from __future__ import annotations

import hashlib
import io
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from renderer import objfile, texgen, unwrap
from renderer.assets import AssetLookup, no_assets
from renderer.cache import LRU, spec_key
from schemas import Limits, SceneError
from schemas.mesh import AssetMesh, BuiltinMesh, FileMesh, InlineMesh

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh. ``positions``, ``normals`` (n, 3) and ``uvs`` (n, 2) float64,
    ``indices`` (m, 3) int32. Normals are unit length, or zero where none can be defined."""

    positions: F64
    normals: F64
    uvs: F64 | None
    indices: NDArray[np.int32]
    normals_computed: bool
    uvs_generated: bool = False  # unwrapped here (``mesh.uvs: "generate"``), not given

    @property
    def center(self) -> F64:
        """Midpoint of the bounding box: positions are uploaded relative to it (float32 keeps
        its precision far from the origin) and the offset is folded into float64 matrices."""
        lo, hi = self.positions.min(axis=0), self.positions.max(axis=0)
        return np.asarray((lo + hi) / 2.0, dtype=np.float64)

    @cached_property
    def shape_digest(self) -> str:
        """sha256 of the positions and indices — all a depth pass reads of the mesh — once per
        mesh (a cached mesh is immutable and kept between jobs, so once per process)."""
        h = hashlib.sha256(b"shape")
        for a in (self.positions, self.indices):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()

    def digest(self) -> str:
        h = hashlib.sha256()
        for a in (self.positions, self.normals, self.indices):
            h.update(np.ascontiguousarray(a).tobytes())
        if self.uvs is not None:
            h.update(np.ascontiguousarray(self.uvs).tobytes())
        return h.hexdigest()[:32]


def unit_normals(normals: F64) -> F64:
    """Normalise; zero-length normals stay zero (texgen marks them not valid)."""
    length = texgen.norm(normals)[:, None]
    ok = length[:, 0] > 0
    out = normals / np.where(ok[:, None], length, 1.0)
    if not ok.all():
        out[~ok] = 0.0
    return out


def vertex_normals(positions: F64, indices: NDArray[np.int32]) -> F64:
    """Area-weighted vertex normals. Degenerate faces add nothing; a vertex touched only by
    degenerate faces gets a zero normal."""
    p = positions[indices]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    acc = np.zeros_like(positions)
    for k in range(3):
        np.add.at(acc, indices[:, k], face)
    return unit_normals(acc)


def _grid(nu: int, nv: int) -> tuple[F64, NDArray[np.int32]]:
    """A (nu+1)×(nv+1) vertex grid: its uvs in [0, 1]² (u fastest) and its CCW triangles —
    (a, b, d) for every cell, then (a, d, c) — written into their arrays column by column."""
    uv = np.empty(((nu + 1) * (nv + 1), 2))
    uv[:, 0] = np.tile(np.linspace(0, 1, nu + 1), nv + 1)
    uv[:, 1] = np.repeat(np.linspace(0, 1, nv + 1), nu + 1)
    a = (np.arange(nv, dtype=np.int32)[:, None] * (nu + 1) + np.arange(nu, dtype=np.int32)).ravel()
    cells = len(a)
    tris = np.empty((2 * cells, 3), dtype=np.int32)
    tris[:cells, 0] = tris[cells:, 0] = a
    tris[:cells, 1] = a + 1
    tris[:cells, 2] = tris[cells:, 1] = a + (nu + 2)
    tris[cells:, 2] = a + (nu + 1)
    return uv, tris


def builtin_mesh(spec: BuiltinMesh) -> Mesh:
    s = spec.subdivisions
    kind = spec.builtin
    if kind in ("sphere", "torus"):
        uv, tris = _grid(8 * s, 4 * s)
        phi = 2 * math.pi * uv[:, 0]
        if kind == "sphere":
            theta = math.pi * uv[:, 1]
            sin_theta = np.sin(theta)
            n = np.empty((len(uv), 3))
            np.multiply(sin_theta, np.sin(phi), out=n[:, 0])
            np.negative(np.cos(theta), out=n[:, 1])
            np.multiply(sin_theta, np.cos(phi), out=n[:, 2])
            pos = n.copy()
        else:
            big, small = 1.0, 0.35
            theta = 2 * math.pi * uv[:, 1] - math.pi
            ring = np.stack([np.sin(phi), np.zeros_like(phi), np.cos(phi)], 1)
            n = ring * -np.cos(theta)[:, None] + np.array([0, 1.0, 0]) * -np.sin(theta)[:, None]
            pos = ring * big + small * n
        return Mesh(pos, unit_normals(n), uv, tris, normals_computed=False)
    uv, tris = _grid(s, s)
    flat = np.concatenate([uv * 2 - 1, np.zeros((len(uv), 1))], 1)
    if kind == "plane":
        normals = np.tile([0.0, 0.0, 1.0], (len(uv), 1))
        return Mesh(flat, normals, uv, tris, normals_computed=False)
    # cube: six copies of the plane, rotated onto the faces of [-1, 1]^3
    faces = [np.eye(3), _rot(1, 90), _rot(1, 180), _rot(1, 270), _rot(0, -90), _rot(0, 90)]
    faces_pos: list[F64] = []
    nrm: list[F64] = []
    uvs: list[F64] = []
    idx: list[NDArray[np.int32]] = []
    for k, r in enumerate(faces):
        faces_pos.append((flat + np.array([0, 0, 1.0])) @ r.T)
        nrm.append(np.tile(r @ [0, 0, 1.0], (len(uv), 1)))
        uvs.append(uv)
        idx.append(tris + k * len(uv))
    return Mesh(
        np.concatenate(faces_pos),
        np.concatenate(nrm),
        np.concatenate(uvs),
        np.concatenate(idx).astype(np.int32),
        normals_computed=False,
    )


def _rot(axis: int, deg: float) -> F64:
    a = math.radians(deg)
    c, s = round(math.cos(a)), round(math.sin(a))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def inline_mesh(spec: InlineMesh) -> Mesh:
    pos = np.asarray(spec.positions, dtype=np.float64)
    uvs = spec.uvs if isinstance(spec.uvs, np.ndarray) else None
    if spec.indices is None:
        idx = np.arange(len(pos), dtype=np.int32).reshape(-1, 3)
    else:
        idx = np.asarray(spec.indices, dtype=np.int32)
    if spec.normals is None:
        return Mesh(pos, vertex_normals(pos, idx), uvs, idx, normals_computed=True)
    return Mesh(pos, unit_normals(np.asarray(spec.normals)), uvs, idx, normals_computed=False)


def file_mesh(spec: FileMesh, limits: Limits) -> Mesh:
    return mesh_from_bytes(spec.payload(), spec.format, "/mesh/data", limits)


def asset_mesh(spec: AssetMesh, limits: Limits, assets: AssetLookup) -> Mesh:
    try:
        found = assets(spec.asset)
    except KeyError:
        raise SceneError.at("/mesh/asset", f"no asset {spec.asset}") from None
    fmt = spec.format or found.format
    if fmt is None:
        raise SceneError.at(
            "/mesh/format", "the asset was uploaded without a mesh format: give one here"
        )
    return mesh_from_bytes(found.data, fmt, "/mesh/asset", limits)


def _trimesh_arrays(
    data: bytes, fmt: str, where: str
) -> tuple[F64, NDArray[np.int64], F64 | None, F64 | None]:
    """Positions, faces, uvs and the file's normals as trimesh loads them."""
    import trimesh

    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=fmt, process=False)
        if isinstance(loaded, trimesh.Scene):
            parts = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
            loaded = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
    except Exception as exc:  # trimesh raises many kinds; each is a bad file, not a crash
        raise SceneError.at(where, f"could not be read as {fmt}: {exc}") from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise SceneError.at(where, f"holds no triangle mesh ({type(loaded).__name__})")
    pos = np.asarray(loaded.vertices, dtype=np.float64)
    uv = getattr(loaded.visual, "uv", None)
    given = loaded._cache.cache.get("vertex_normals")
    return pos, np.asarray(loaded.faces), None if uv is None else np.asarray(uv), given


def mesh_from_bytes(
    data: bytes, fmt: str, where: str, limits: Limits, *, fast_obj: bool = True
) -> Mesh:
    """Load a mesh file, keeping its vertices as stored; ``where`` is the pointer errors
    name. An OBJ is read by ``renderer.objfile`` where it can (``fast_obj``; the same arrays
    as trimesh's), anything else by trimesh."""
    fast = objfile.read(data) if fast_obj and fmt == "obj" else None
    if fast is not None:
        pos, faces, uv, given = fast.positions, fast.faces, fast.uvs, fast.normals
    else:
        pos, faces, uv, given = _trimesh_arrays(data, fmt, where)
    if len(pos) == 0 or faces.ndim != 2 or len(faces) == 0:
        raise SceneError.at(where, f"holds no triangles (a truncated {fmt} file?)")
    if len(pos) > limits.vertices:
        raise SceneError.at(where, f"{len(pos)} vertices exceed the limit of {limits.vertices}")
    if len(faces) > limits.triangles:
        raise SceneError.at(where, f"{len(faces)} triangles exceed the limit of {limits.triangles}")
    if faces.min() < 0 or faces.max() >= len(pos):
        raise SceneError.at(where, "has face indices out of range")
    if not np.isfinite(pos).all():
        raise SceneError.at(where, "has non-finite vertex positions")
    idx = faces.astype(np.int32)
    uvs = np.asarray(uv, dtype=np.float64) if uv is not None and len(uv) == len(pos) else None
    if uvs is not None and not np.isfinite(uvs).all():
        raise SceneError.at(where, "has non-finite texture coordinates")
    if given is not None and len(given) == len(pos) and np.isfinite(given).all():
        return Mesh(
            pos, unit_normals(np.asarray(given, dtype=np.float64)), uvs, idx, normals_computed=False
        )
    return Mesh(pos, vertex_normals(pos, idx), uvs, idx, normals_computed=True)


def unwrapped(mesh: Mesh) -> Mesh:
    """``mesh`` with xatlas's uvs (``renderer.unwrap``), its vertices split on the seams
    (positions, normals copied from the vertex each new one came from)."""
    atlas = unwrap.unwrap(mesh.positions, mesh.indices)
    return Mesh(
        positions=np.ascontiguousarray(mesh.positions[atlas.source]),
        normals=np.ascontiguousarray(mesh.normals[atlas.source]),
        uvs=atlas.uvs,
        indices=atlas.indices,
        normals_computed=mesh.normals_computed,
        uvs_generated=True,
    )


def _nbytes(mesh: Mesh) -> int:
    uv = 0 if mesh.uvs is None else mesh.uvs.nbytes
    return mesh.positions.nbytes + mesh.normals.nbytes + mesh.indices.nbytes + uv


MESH_CACHE: LRU[Mesh] = LRU(256 * 1024 * 1024, _nbytes)


def load_mesh(
    spec: BuiltinMesh | FileMesh | InlineMesh | AssetMesh,
    limits: Limits,
    assets: AssetLookup = no_assets,
) -> Mesh:
    """Load (or take from this process's cache) the mesh a scene names."""

    def make() -> Mesh:
        if isinstance(spec, BuiltinMesh):
            return builtin_mesh(spec)
        if isinstance(spec, InlineMesh):
            return inline_mesh(spec)
        if isinstance(spec, AssetMesh):
            return asset_mesh(spec, limits, assets)
        return file_mesh(spec, limits)

    def frozen() -> Mesh:
        mesh = make()
        if isinstance(getattr(spec, "uvs", None), str) and mesh.uvs is None:  # "generate"
            mesh = unwrapped(mesh)
        for a in (mesh.positions, mesh.normals, mesh.uvs, mesh.indices):
            if a is not None:
                a.flags.writeable = False
        return mesh

    mesh = MESH_CACHE.get_or_make(spec_key(spec), frozen)
    if len(mesh.positions) > limits.vertices or len(mesh.indices) > limits.triangles:
        raise SceneError.at("/mesh", "the mesh exceeds the vertex or triangle limit")
    return mesh
