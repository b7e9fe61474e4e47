"""Meshes a scene names: builtin, inline arrays, a file, or an uploaded asset (DESIGN §4)."""

from __future__ import annotations

import base64
from typing import Annotated, Literal, get_args

import numpy as np
from pydantic import Discriminator, Field, Tag, ValidationInfo, model_validator

from schemas.arrays import Rows2, Rows3, Triangles
from schemas.base import AssetId, AtMost, Base64Text, Strict, by_keys, fail, limits_of


class BuiltinMesh(Strict):
    """A generated mesh with normals and UVs. ``subdivisions`` = s gives a sphere or torus of
    8s × 4s quads, a plane of s × s quads and a cube of s × s quads per face."""

    builtin: Literal["sphere", "torus", "plane", "cube"]
    subdivisions: Annotated[int, Field(ge=1), AtMost("builtin_subdivisions")] = 4

    def counts(self) -> tuple[int, int]:
        """(vertices, triangles) this mesh will have."""
        s = self.subdivisions
        if self.builtin in ("sphere", "torus"):
            return (8 * s + 1) * (4 * s + 1), 2 * 8 * s * 4 * s
        if self.builtin == "plane":
            return (s + 1) ** 2, 2 * s * s
        return 6 * (s + 1) ** 2, 6 * 2 * s * s


class InlineMesh(Strict):
    """Arrays given in the request. Without ``indices`` every 3 positions form a triangle."""

    positions: Rows3
    normals: Rows3 | None = None
    uvs: (
        Annotated[
            Annotated[Rows2, Tag("~rows")] | Annotated[Literal["generate"], Tag("~generate")],
            Discriminator(lambda v: "~generate" if isinstance(v, str) else "~rows"),
        ]
        | None
    ) = Field(None, description="(n, 2) uvs, or 'generate': unwrap with xatlas (DESIGN §14)")
    indices: Triangles | None = None

    @model_validator(mode="after")
    def _consistent(self, info: ValidationInfo) -> InlineMesh:
        limits = limits_of(info)
        n = len(self.positions)
        if n == 0:
            raise fail("must hold at least one vertex", "positions")
        if n > limits.vertices:
            raise fail(f"{n} vertices exceed the limit of {limits.vertices}", "positions")
        for name in ("normals", "uvs"):
            arr = getattr(self, name)
            if isinstance(arr, np.ndarray) and len(arr) != n:
                raise fail(f"has {len(arr)} rows but positions has {n}", name)
        if self.indices is None:
            if n % 3:
                raise fail("without indices the vertex count must be a multiple of 3", "positions")
            tris = n // 3
        else:
            tris = len(self.indices)
            if tris == 0:
                raise fail("must hold at least one triangle", "indices")
            bad = np.argwhere((self.indices < 0) | (self.indices >= n))
            if len(bad):
                i, j = bad[0]
                raise fail(
                    f"index {self.indices[i, j]} is out of range [0, {n})", "indices", f"{i}/{j}"
                )
        if tris > limits.triangles:
            raise fail(f"{tris} triangles exceed the limit of {limits.triangles}", "indices")
        return self


MeshFormat = Literal["obj", "glb", "gltf", "ply", "stl", "off"]
MESH_FORMATS: tuple[str, ...] = get_args(MeshFormat)


GenerateUvs = Annotated[
    Literal["generate"] | None,
    Field(
        description="'generate': where the file has no uvs, unwrap the mesh with xatlas"
        " (DESIGN §14; its vertices split along the charts' seams, and every export follows)"
    ),
]


class FileMesh(Strict):
    """A mesh file (base64), loaded with trimesh without merging or reordering vertices."""

    data: Annotated[str, Field(description="base64 of the file's bytes"), Base64Text()]
    format: MeshFormat
    uvs: GenerateUvs = None

    def payload(self) -> bytes:
        return base64.b64decode(self.data)


class AssetMesh(Strict):
    """A mesh file uploaded once as an asset. ``format`` defaults to the one the asset was
    uploaded with."""

    asset: AssetId
    format: MeshFormat | None = None
    uvs: GenerateUvs = None


Mesh = Annotated[
    Annotated[BuiltinMesh, Tag("~builtin")]
    | Annotated[FileMesh, Tag("~file")]
    | Annotated[InlineMesh, Tag("~inline")]
    | Annotated[AssetMesh, Tag("~asset")],
    Discriminator(
        by_keys(
            {"builtin": "~builtin", "data": "~file", "positions": "~inline", "asset": "~asset"},
            "mesh_kind",
        ),
        custom_error_type="mesh_kind",
        custom_error_message="must have one of 'builtin', 'positions', 'data' or 'asset'",
    ),
]
