"""The glb's binary chunk and the document every part of scene.glb writes into: buffer views
(4-byte aligned), accessors over them, nodes, extensions used, notes; and float32, which glTF
stores, checked before anything is written."""

from __future__ import annotations

from typing import Any

import numpy as np
import pygltflib as gl
from numpy.typing import ArrayLike, NDArray

from renderer.export.gltf_math import fits
from schemas import SceneError

F64 = NDArray[np.float64]

COMPONENTS = {
    np.dtype(np.float32): gl.FLOAT,
    np.dtype(np.uint16): gl.UNSIGNED_SHORT,
    np.dtype(np.uint32): gl.UNSIGNED_INT,
}
VEC: dict[int, str] = {1: gl.SCALAR, 2: gl.VEC2, 3: gl.VEC3, 4: gl.VEC4}


class Buffer:
    """The binary chunk: buffer views (4-byte aligned) and accessors over them."""

    def __init__(self, doc: gl.GLTF2) -> None:
        self.doc = doc
        self.data = bytearray()

    def view(self, raw: bytes, target: int | None = None) -> int:
        self.data.extend(b"\0" * (-len(self.data) % 4))
        self.doc.bufferViews.append(
            gl.BufferView(buffer=0, byteOffset=len(self.data), byteLength=len(raw), target=target)
        )
        self.data.extend(raw)
        return len(self.doc.bufferViews) - 1

    def accessor(
        self, array: NDArray[Any], kind: str, target: int | None = None, bounds: bool = False
    ) -> int:
        """An accessor of ``array`` (float32, uint16 or uint32; (n,) or (n, C))."""
        component = COMPONENTS[array.dtype]
        array = np.ascontiguousarray(array)
        flat = array.reshape(len(array), -1)
        lo = hi = None
        if bounds:
            lo = [float(v) for v in flat.min(axis=0)]
            hi = [float(v) for v in flat.max(axis=0)]
        self.doc.accessors.append(
            gl.Accessor(
                bufferView=self.view(array.tobytes(), target),
                componentType=component,
                count=len(array),
                type=kind,
                min=lo,
                max=hi,
            )
        )
        return len(self.doc.accessors) - 1

    def close(self) -> None:
        """The chunk padded to 4 bytes and its length in the buffer."""
        self.data.extend(b"\0" * (-len(self.data) % 4))
        self.doc.buffers[0].byteLength = len(self.data)


class Document:
    """The glTF document being written, its binary chunk, the extensions it uses and the notes
    that go to ``extras.texgen.notes``."""

    def __init__(self) -> None:
        self.doc = gl.GLTF2(
            asset=gl.Asset(version="2.0", generator="Texgen"),
            scene=0,
            scenes=[gl.Scene(nodes=[])],
            buffers=[gl.Buffer(byteLength=0)],
        )
        self.buf = Buffer(self.doc)
        self.used: list[str] = []
        self.notes: list[str] = []

    def extension(self, name: str) -> None:
        if name not in self.used:
            self.used.append(name)

    def node(self, node: gl.Node) -> int:
        """``node`` added to the document and to its scene; its index."""
        self.doc.nodes.append(node)
        self.doc.scenes[0].nodes.append(len(self.doc.nodes) - 1)
        return len(self.doc.nodes) - 1


def f32(a: ArrayLike, pointer: str, what: str) -> NDArray[np.float32]:
    """``a`` as float32, or a SceneError at ``pointer`` where glTF's float32 cannot hold it."""
    v = np.asarray(a, dtype=np.float64)
    if not fits(v):
        raise SceneError.at(
            pointer, f"{what} is beyond float32 (|x| ≤ 3.4e38), which scene.glb stores"
        )
    return np.ascontiguousarray(v, dtype=np.float32)


def gltf_uv(st: F64, pointer: str, what: str) -> NDArray[np.float32]:
    """GL (s, t) → glTF (u, v) = (s, 1 − t)."""
    return f32(np.column_stack([st[:, 0], 1.0 - st[:, 1]]), pointer, what)


def vec(a: NDArray[Any]) -> str:
    """The accessor type of ``a``'s rows: SCALAR, VEC2, VEC3 or VEC4."""
    return VEC[int(a.shape[1])]
