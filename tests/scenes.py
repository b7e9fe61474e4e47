"""Scenes that give every optional field of each effect explicitly (DESIGN §11: the
canonical-scene round trip and the service runs are tested on them)."""

from __future__ import annotations

from typing import Any

BASE: dict[str, Any] = {
    "mesh": {"builtin": "sphere", "subdivisions": 4},
    "model": {"translate": [0.0, 0.1, 0.0], "rotate_deg": [5.0, 10.0, 0.0], "scale": [1, 1, 1]},
    "camera": {
        "eye": [0, 0.5, 3],
        "target": [0, 0, 0],
        "up": [0, 1, 0],
        "fov_y_deg": 45,
        "near": 0.1,
        "far": 100,
        "aspect": 1,
        "orbit": {"frames": 2, "elevation_deg": 10, "distance": 3, "start_deg": 0},
    },
    "textures": {"grid": {"builtin": "uv-grid", "size": 32, "linear": False}},
    "base_color": [1, 1, 1, 1],
    "frames": {"times": [0.0, 0.5]},
    "output": {
        "width": 32,
        "height": 32,
        "formats": ["png", "exr", "webp", "gif", "glb", "usdz"],
        "fps": 12,
        "png_bits": 8,
        "exr_type": "half",
        "background": [0, 0, 0, 0],
        "texcoords": "npz",
    },
    "report": {"accuracy": False, "accuracy_samples": 4, "mask": True},
    "quality": "balanced",
}
SAMPLER = {
    "texture": "grid",
    "filter": "trilinear",
    "anisotropy": 1,
    "border_color": [0, 0, 0, 0],
    "combine": "modulate",
    "strength": 1,
}
LAYERS: dict[str, dict[str, Any]] = {
    # the case: an explicit texture matrix (the seed's first effect)
    "matrix_explicit": {
        **SAMPLER,
        "effect": "matrix",
        "address": "repeat",
        "source": "uv",
        "matrix": [[2, 0, 0.25], [0, 2, -0.1], [0, 0, 1]],
        "center": [0.25, 0.75],
        "scroll_per_s": [0.1, 0],
        "rotate_deg_per_s": 12,
    },
    "matrix_trs": {
        **SAMPLER,
        "effect": "matrix",
        "address": "mirror",
        "source": "position_eye",
        "offset": [0.1, 0.2],
        "rotate_deg": 15,
        "scale": [2, 1.5],
        "center": [0.5, 0.5],
        "scroll_per_s": [0.25, 0],
        "rotate_deg_per_s": 30,
    },
    "projector": {
        **SAMPLER,
        "effect": "projector",
        "address": "border",
        "eye": [2, 2.5, 2],
        "target": [0, 0, 0],
        "up": [0, 1, 0],
        "projection": "perspective",
        "fov_y_deg": 35,
        "height": 2,
        "aspect": 1,
        "near": 0.1,
        "far": 50,
        "backface": "lighting",
        "depth_clip": True,
    },
    "sphere_map": {**SAMPLER, "effect": "sphere_map", "address": "edge", "mode": "normal"},
    "environment": {
        **SAMPLER,
        "effect": "environment",
        "address": "edge",
        "mapping": "equirect",
        "vector": "reflection",
        "rotate_y_deg": 40,
    },
}


def full(effect: str) -> dict[str, Any]:
    """A small scene with one layer of ``effect`` (a key of LAYERS), every field given."""
    return {**BASE, "layers": [LAYERS[effect]]}
