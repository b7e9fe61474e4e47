"""Texture coordinates per layer and per vertex (numpy only), and their files (DESIGN §4):
``texcoords.npz`` (``npz``) and ``texcoords.json`` (``json``); and the scene with them as
glTF carries them, ``scene.glb`` (DESIGN §15, ``glb``)."""

from __future__ import annotations

from renderer.export.coords import LayerCoords, compute, export_bytes, per_frame
from renderer.export.glb import GLB_FILE, write_glb
from renderer.export.json import write_json
from renderer.export.npz import write_npz

__all__ = [
    "GLB_FILE",
    "LayerCoords",
    "compute",
    "export_bytes",
    "per_frame",
    "write_glb",
    "write_json",
    "write_npz",
]
