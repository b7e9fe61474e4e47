"""Texture coordinates per layer and per vertex (numpy only), and their files (DESIGN §4):
``texcoords.npz`` (``npz``) and ``texcoords.json`` (``json``); and the scene with them as
glTF carries them, ``scene.glb`` (DESIGN §15, ``glb``), and as USD does, ``scene.usdz`` /
``scene.usda`` (DESIGN §26, ``usd``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from renderer.export.coords import LayerCoords, compute, export_bytes, per_frame
from renderer.export.json import write_json
from renderer.export.npz import write_npz

if TYPE_CHECKING:
    from renderer.export.glb import Loaded
    from renderer.export.usd import Loaded as UsdLoaded
    from schemas.scene import Scene

GLB_FILE = "scene.glb"
USDZ_FILE = "scene.usdz"
USDA_FILE = "scene.usda"
USD_FILES = {"usdz": USDZ_FILE, "usda": USDA_FILE}
"""The file of each USD format in ``output.formats`` (a usda's textures: ``textures/``)."""


def write_glb(
    path: Path,
    scene: Scene,
    inputs: Loaded,
    coords: list[LayerCoords],
    bakes: dict[int, NDArray[np.float32]] | None = None,
) -> list[str]:
    """``renderer.export.glb.write_glb``, imported on first use: pygltflib (with
    dataclasses_json and marshmallow, ≈ 60 ms) loads only in a job that writes a glb."""
    from renderer.export.glb import write_glb as write

    return write(path, scene, inputs, coords, bakes)


def write_usd(
    path: Path,
    scene: Scene,
    inputs: UsdLoaded,
    coords: list[LayerCoords],
    bakes: dict[int, NDArray[np.float32]] | None = None,
) -> list[str]:
    """``renderer.export.usd.write_usd``, imported on first use: pxr (usd-core, ≈ 0.35 s)
    loads only in a job that writes a usdz or usda."""
    from renderer.export.usd import write_usd as write

    return write(path, scene, inputs, coords, bakes)


__all__ = [
    "GLB_FILE",
    "USDA_FILE",
    "USDZ_FILE",
    "USD_FILES",
    "LayerCoords",
    "compute",
    "export_bytes",
    "per_frame",
    "write_glb",
    "write_json",
    "write_npz",
    "write_usd",
]
