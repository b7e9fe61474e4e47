"""A glb read back with pygltflib: its JSON and any accessor as a numpy array."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib as gl

COMPONENTS = {gl.FLOAT: np.float32, gl.UNSIGNED_SHORT: np.uint16, gl.UNSIGNED_INT: np.uint32}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


class Glb:
    def __init__(self, path: Path) -> None:
        self.doc = gl.GLTF2.load_binary(str(path))
        self.json: dict[str, Any] = json.loads(self.doc.to_json())
        self.blob = self.doc.binary_blob()

    def accessor(self, index: int) -> np.ndarray:
        acc = self.json["accessors"][index]
        view = self.json["bufferViews"][acc["bufferView"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        dtype = np.dtype(COMPONENTS[acc["componentType"]])
        width = WIDTH[acc["type"]]
        data = np.frombuffer(self.blob, dtype=dtype, count=acc["count"] * width, offset=start)
        return data.reshape(acc["count"], width) if width > 1 else data

    @property
    def attributes(self) -> dict[str, int]:
        attrs: dict[str, int] = self.json["meshes"][0]["primitives"][0]["attributes"]
        return {k: v for k, v in attrs.items() if v is not None}

    def attribute(self, name: str) -> np.ndarray:
        return self.accessor(self.attributes[name])

    @property
    def base_texture(self) -> dict[str, Any]:
        info: dict[str, Any] = self.json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
        return info

    @property
    def texgen(self) -> dict[str, Any]:
        extras: dict[str, Any] = self.json["extras"]["texgen"]
        return extras


def gltf_matrix(transform: dict[str, Any]) -> np.ndarray:
    """KHR_texture_transform as viewers apply it to (u, v, 1) (T · R · S, with glTF's rotation
    [[cos, sin], [−sin, cos]] in its v-down space: KhronosGroup/glTF #1563, three.js)."""
    ox, oy = transform.get("offset", (0.0, 0.0))
    r = transform.get("rotation", 0.0)
    sx, sy = transform.get("scale", (1.0, 1.0))
    c, s = np.cos(r), np.sin(r)
    return np.array([[c * sx, s * sy, ox], [-s * sx, c * sy, oy], [0.0, 0.0, 1.0]])


def to_gltf(st: np.ndarray) -> np.ndarray:
    return np.column_stack([st[:, 0], 1.0 - st[:, 1]])
