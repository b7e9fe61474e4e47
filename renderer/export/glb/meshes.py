"""The glb's mesh: one primitive in the coordinate export's vertex order — POSITION, NORMAL,
TEXCOORD_0 = the mesh uvs (glTF orientation, v = 1 − t), indices — on a node that carries the
model matrix (or, where it shears, POSITION and NORMAL with it baked in); and the uv sets and
raw attributes layers add to it."""

from __future__ import annotations

import numpy as np
import pygltflib as gl
from numpy.typing import NDArray

from renderer import texgen
from renderer import transforms as tf
from renderer.export.glb.accessors import Document, f32, gltf_uv, vec
from renderer.export.glb.materials import node_trs
from renderer.meshes import Mesh, unit_normals

F64 = NDArray[np.float64]


class MeshPart:
    """The primitive of ``mesh`` written into ``d`` (its node placed by ``model``), and the
    attribute sets added to it after."""

    def __init__(self, d: Document, mesh: Mesh, model: F64) -> None:
        self.d = d
        buf = d.buf
        positions, normals = mesh.positions, mesh.normals
        node = gl.Node(name="mesh", mesh=0)
        baked = False
        if not node_trs(node, model, "/model", "the model matrix"):  # shear: bake it
            positions = (texgen.homogeneous(positions) @ model.T)[:, :3]
            normals = unit_normals(normals @ tf.normal_matrix(model)[:3, :3].T)
            d.notes.append("the model matrix has shear: baked into POSITION and NORMAL")
            baked = True
        d.node(node)
        normals32 = np.ascontiguousarray(normals, dtype=np.float32)  # unit or zero
        length = np.linalg.norm(normals32, axis=1)
        zero = ~(length > 0.5)
        if zero.any():  # glTF normals are unit length; Texgen's may be zero (none defined)
            normals32[zero] = (0.0, 0.0, 1.0)
            d.notes.append(
                f"{int(zero.sum())} vertices have no normal (zero in Texgen): NORMAL (0, 0, 1)"
            )
        normals32 /= np.linalg.norm(normals32, axis=1, keepdims=True)
        where = "a vertex position" + (" after the model" if baked else "")
        self.attrs = gl.Attributes(
            POSITION=buf.accessor(
                f32(positions, "/mesh", where), gl.VEC3, gl.ARRAY_BUFFER, bounds=True
            ),
            NORMAL=buf.accessor(normals32, gl.VEC3, gl.ARRAY_BUFFER),
        )
        self.sets = 0
        if mesh.uvs is not None:
            uv0 = gltf_uv(mesh.uvs, "/mesh", "a uv")
            self.attrs.TEXCOORD_0 = buf.accessor(uv0, gl.VEC2, gl.ARRAY_BUFFER)
            self.sets = 1
        index = np.uint16 if len(positions) < 0xFFFF else np.uint32
        indices = buf.accessor(
            mesh.indices.reshape(-1).astype(index), gl.SCALAR, gl.ELEMENT_ARRAY_BUFFER
        )
        self.primitive = gl.Primitive(
            attributes=self.attrs, indices=indices, mode=gl.TRIANGLES, material=0
        )

    def uv_set(self, uv: F64, pointer: str) -> int:
        """A baked coordinate as the next TEXCOORD_k; k."""
        k = self.sets
        data = gltf_uv(uv, pointer, "a baked coordinate")
        setattr(self.attrs, f"TEXCOORD_{k}", self.d.buf.accessor(data, gl.VEC2, gl.ARRAY_BUFFER))
        self.sets += 1
        return k

    def attribute(self, name: str, values: F64, pointer: str) -> None:
        """An application-specific attribute (``_TEXGEN_…``) of ``values`` (n, C)."""
        data = f32(values, pointer, "a coordinate")
        setattr(self.attrs, name, self.d.buf.accessor(data, vec(values), gl.ARRAY_BUFFER))
