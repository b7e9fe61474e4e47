"""Ray queries on the scene's mesh in world space, in float64 geometry (trimesh, with Embree
through ``embreex`` when it is installed; trimesh's own triangle tests otherwise, slower)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from renderer.env import Env

F64 = NDArray[np.float64]
Mask = NDArray[np.bool_]
EPS_REL = 1e-6  # DESIGN §13: ε = 1e-6 × the bounding box's diagonal


def world_mesh(env: Env) -> tuple[Any, float]:
    """The mesh under the model matrix as a trimesh (kept on the env: one BVH per job), and
    ε for it."""
    cached = env.__dict__.get("_ray_mesh")
    if cached is None:
        import trimesh

        world = env.centred @ env.model_c[:3, :3].T + env.model_c[:3, 3]
        mesh = trimesh.Trimesh(world, env.mesh.indices, process=False, validate=False)
        diag = float(np.linalg.norm(world.max(axis=0) - world.min(axis=0)))
        cached = env.__dict__["_ray_mesh"] = (mesh, EPS_REL * max(diag, 1e-300))
    return cached


def blocked(env: Env, points: F64, eye: F64, *, direction: F64 | None = None) -> Mask:
    """Whether the segment from each world point to ``eye`` (or, given ``direction``, the
    ray from it along that unit direction: an orthographic projector) meets the mesh farther
    than ε from the point (and, for a segment, before the eye)."""
    mesh, eps = world_mesh(env)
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
    if not todo.any():
        return out
    idx = np.flatnonzero(todo)
    origins = points[idx] + dirs[idx] * eps
    locations, rays, _ = mesh.ray.intersects_location(origins, dirs[idx], multiple_hits=False)
    if len(rays):
        dist = np.linalg.norm(locations - origins[rays], axis=1)
        out[idx[rays]] = dist < reach[idx[rays]] - 2 * eps
    return out


def world_points(env: Env, centred: F64) -> F64:
    """Centred object-space points in world space (float64)."""
    return np.asarray(centred @ env.model_c[:3, :3].T + env.model_c[:3, 3])
