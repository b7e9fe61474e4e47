"""Ray queries on the scene's mesh in world space (DESIGN §13's occlusion): Embree's occlusion
query through ``embreex`` (a dependency), each ray cut at the segment's far end; where embreex
is not installed (a platform without its wheels), trimesh's own ray tests, which need
``rtree``, and are about 10× slower.

The points and the eye are float64; Embree intersects in float32, so the mesh goes to it
relative to its bounding box's corner (float32's rounding then is ~6e-8 of the box, an order of
magnitude inside ε = 1e-6 × the box's diagonal)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from renderer.cache import LRU
from renderer.env import Env

F64 = NDArray[np.float64]
Mask = NDArray[np.bool_]
EPS_REL = 1e-6  # DESIGN §13: ε = 1e-6 × the bounding box's diagonal
FAR = 3.0e38  # a ray without an end (an orthographic projector's): float32's largest


class _Scene:
    """The world-space mesh as Embree sees it: once per job (kept on the env), and kept between
    jobs of the same mesh shape under the same model matrix (``RAY_SCENES``)."""

    def __init__(self, env: Env) -> None:
        world = world_points(env, env.centred)
        self.origin = world.min(axis=0)
        self.eps = EPS_REL * max(float(np.linalg.norm(world.max(axis=0) - self.origin)), 1e-300)
        self.faces = np.ascontiguousarray(env.mesh.indices, dtype=np.int32)
        self.world = world
        self.embree: Any = None
        try:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh
        except ImportError:  # pragma: no cover - embreex is a dependency
            return
        self.embree = rtcore_scene.EmbreeScene()
        local = np.ascontiguousarray(world - self.origin, dtype=np.float32)
        TriangleMesh(scene=self.embree, vertices=local, indices=self.faces)

    def hits(self, origins: F64, dirs: F64, reach: F64) -> Mask:
        """Whether each ray meets the mesh before ``reach`` along it."""
        if self.embree is not None:
            local = np.ascontiguousarray(origins - self.origin, dtype=np.float32)
            dists = np.minimum(reach, FAR).astype(np.float32)
            found = self.embree.run(
                local, np.ascontiguousarray(dirs, dtype=np.float32), query="OCCLUDED", dists=dists
            )
            hit: Mask = np.asarray(found) != -1
            return hit
        import trimesh

        mesh = trimesh.Trimesh(self.world, self.faces, process=False, validate=False)
        locations, rays, _ = mesh.ray.intersects_location(origins, dirs, multiple_hits=False)
        out = np.zeros(len(origins), dtype=bool)
        if len(rays):
            dist = np.linalg.norm(locations - origins[rays], axis=1)
            out[rays] = dist < reach[rays]
        return out


def _nbytes(scene: _Scene) -> int:
    """The world points and faces, and Embree's copy and BVH (about as much again, twice)."""
    return 3 * (scene.world.nbytes + scene.faces.nbytes)


# The process's ray scenes: a later job of the same mesh under the same model (an interactive
# client moving the camera, DESIGN §29) casts into the BVH the first one built.
RAY_SCENES: LRU[_Scene] = LRU(128 * 1024 * 1024, _nbytes)


def scene_of(env: Env) -> _Scene:
    cached: _Scene | None = env.__dict__.get("_ray_scene")
    if cached is None:
        key = env.mesh.shape_digest + np.ascontiguousarray(env.model_c).tobytes().hex()
        cached = env.__dict__["_ray_scene"] = RAY_SCENES.get_or_make(key, lambda: _Scene(env))
    return cached


def blocked(env: Env, points: F64, eye: F64, *, direction: F64 | None = None) -> Mask:
    """Whether the segment from each world point to ``eye`` (or, given ``direction``, the
    ray from it along that unit direction: an orthographic projector) meets the mesh farther
    than ε from the point (and, for a segment, before the eye)."""
    scene = scene_of(env)
    eps = scene.eps
    n = len(points)
    if direction is not None:
        dirs = np.tile(direction, (n, 1))
        reach = np.full(n, np.inf)
    else:
        d = eye - points
        reach = np.linalg.norm(d, axis=1)
        dirs = np.divide(d, reach[:, None], out=np.zeros_like(d), where=reach[:, None] > 0)
    out = np.zeros(n, dtype=bool)
    todo = reach > 2 * eps
    if todo.any():
        idx = np.flatnonzero(todo)
        origins = points[idx] + dirs[idx] * eps
        out[idx] = scene.hits(origins, dirs[idx], reach[idx] - 2 * eps)
    return out


def world_points(env: Env, centred: F64) -> F64:
    """Centred object-space points in world space (float64)."""
    return np.asarray(centred @ env.model_c[:3, :3].T + env.model_c[:3, 3])
