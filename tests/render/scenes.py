"""Scenes on the real assets, framed so each mesh fills a unit-ish box at the origin."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from tests.conftest import asset_mesh, asset_texture


def fit_model(
    assets: Path, name: str, rotate_deg: tuple[float, float, float] = (0, 0, 0), size: float = 2.0
) -> list[list[float]]:
    """A 4×4 model matrix that centres the mesh, scales it to ``size`` across, then rotates."""
    bounds = trimesh.load(assets / "meshes" / f"{name}.obj", process=False).bounds
    s = size / float(np.max(bounds[1] - bounds[0]))
    c = (bounds[0] + bounds[1]) / 2
    from renderer import transforms as tf

    m = tf.trs([0, 0, 0], rotate_deg, [1, 1, 1]) @ tf.scale([s, s, s]) @ tf.translate(-c)
    rows: list[list[float]] = m.tolist()
    return rows


def scene(
    assets: Path,
    mesh: str,
    layers: list[dict[str, Any]],
    textures: dict[str, Any],
    *,
    rotate: tuple[float, float, float] = (0, 0, 0),
    size: int = 96,
    eye: tuple[float, float, float] = (0, 0.3, 3.2),
    **extra: Any,
) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "mesh": asset_mesh(assets, mesh),
        "model": fit_model(assets, mesh, rotate),
        "camera": {"eye": list(eye), "target": [0, 0, 0], "fov_y_deg": 40},
        "textures": textures,
        "layers": layers,
        "output": {"width": size, "height": size, "formats": ["png", "exr"], "texcoords": "none"},
        "quality": {"msaa": 4},
    }
    doc.update(extra)
    return doc


def spot_scroll(assets: Path) -> dict[str, Any]:
    return scene(
        assets,
        "spot",
        [
            {
                "effect": "matrix",
                "texture": "cow",
                "scroll_per_s": [0.2, 0.1],
                "rotate_deg_per_s": 20,
            }
        ],
        {"cow": asset_texture(assets, "spot_texture.png")},
        rotate=(0, 150, 0),
        frames={"times": [0.0, 1.5]},
    )


def bunny_projector(assets: Path, backface: str) -> dict[str, Any]:
    # Projector in front (+Z), camera behind (−Z): what the camera sees faces away from it.
    return scene(
        assets,
        "stanford-bunny",
        [
            {
                "effect": "projector",
                "texture": "spot",
                "eye": [0, 0, 4],
                "target": [0, 0, 0],
                "fov_y_deg": 40,
                "backface": backface,
                "combine": "add",
            }
        ],
        {"spot": {"builtin": "spot", "size": 128}},
        eye=(0.0, 0.3, -3.2),
        base_color=[0.05, 0.05, 0.05, 1.0],
    )


def teapot_sphere(assets: Path, mode: str) -> dict[str, Any]:
    return scene(
        assets,
        "teapot",
        [{"effect": "sphere_map", "texture": "env", "mode": mode, "combine": "replace"}],
        {"env": {"sphere_map_from": asset_texture(assets, "pisa.jpg"), "size": 256}},
        rotate=(20, 30, 0),
    )


def teapot_environment(assets: Path, mapping: str) -> dict[str, Any]:
    """The teapot reflecting field.jpg as an equirect map, or converted to a cube or a
    dual-paraboloid map, turned by 60° (view-independent: world space)."""
    textures = {"pano": asset_texture(assets, "field.jpg")}
    name = "pano"
    if mapping != "equirect":
        name = "env"
        textures["env"] = {"convert": "pano", "from": "equirect", "to": mapping, "size": 256}
    layer = {
        "effect": "environment",
        "texture": name,
        "mapping": mapping,
        "rotate_y_deg": 60,
        "combine": "replace",
    }
    return scene(assets, "teapot", [layer], textures, rotate=(20, 30, 0))


def combined(assets: Path) -> dict[str, Any]:
    return scene(
        assets,
        "spot",
        [
            {"effect": "matrix", "texture": "cow", "scroll_per_s": [0.1, 0]},
            {
                "effect": "projector",
                "texture": "spot",
                "eye": [1, 1.5, 3],
                "target": [0, 0, 0],
                "fov_y_deg": 25,
                "combine": "add",
                "strength": 0.7,
            },
            {
                "effect": "sphere_map",
                "texture": "env",
                "mode": "reflection",
                "combine": "mix",
                "strength": 0.3,
            },
        ],
        {
            "cow": asset_texture(assets, "spot_texture.png"),
            "spot": {"builtin": "spot"},
            "env": {"sphere_map_from": asset_texture(assets, "pisa.jpg"), "size": 128},
        },
        rotate=(0, 150, 0),
        frames={"times": [0.5]},
    )
