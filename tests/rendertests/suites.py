"""Tiny suites on disk for the runner's tests: 32² scenes of builtin meshes (one names an
OBJ file beside it), their references made by rendering them once."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

SIDE = 32
TETRA = (
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
    "f 1/1 3/3 2/2\nf 1/1 2/2 4/4\nf 1/1 4/4 3/3\nf 2/2 3/3 4/4\n"
)


def case_doc(mesh: dict[str, Any], frames: int = 1, **expect: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "mesh": mesh,
        "textures": {"grid": {"builtin": "uv-grid", "size": 32}},
        "layers": [{"effect": "matrix", "texture": "grid", "scroll_per_s": [0.25, 0]}],
        "frames": {"times": [0.25 * k for k in range(frames)]},
        "output": {"width": SIDE, "height": SIDE, "formats": ["png"], "texcoords": "none"},
        "camera": {"eye": [1.5, 1.2, 2.4], "target": [0, 0, 0], "fov_y_deg": 40},
    }
    if expect:
        doc["expect"] = expect
    return doc


CASES: dict[str, dict[str, Any]] = {
    "cube": case_doc({"builtin": "cube"}, frames=2),
    "sphere": case_doc({"builtin": "sphere", "subdivisions": 3}),
    "tetra": case_doc({"file": "meshes/tetra.obj"}, warn=0.001),
}


def write_suite(root: Path, cases: dict[str, dict[str, Any]] = CASES) -> Path:
    """The suite's JSON files (no references yet)."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "meshes").mkdir(exist_ok=True)
    (root / "meshes" / "tetra.obj").write_text(TETRA)
    for name, doc in cases.items():
        (root / f"{name}.json").write_text(json.dumps(doc, indent=1))
    return root


def paint(path: Path, side: int = 6) -> None:
    """Invert a square in the middle of an image (a reference that no longer matches)."""
    px = np.asarray(Image.open(path)).copy()
    mid = slice(SIDE // 2 - side // 2, SIDE // 2 + side - side // 2)
    px[mid, mid, :3] = 255 - px[mid, mid, :3]
    Image.fromarray(px).save(path)


def nudge(path: Path, steps: int = 1) -> None:
    """Every channel of the covered pixels ``steps`` 8-bit steps up: under abs's fail, over a
    warn of 0.001."""
    px = np.asarray(Image.open(path)).astype(int)
    covered = px[..., 3] > 0
    px[covered, :3] = np.clip(px[covered, :3] + steps, 0, 255)
    Image.fromarray(px.astype(np.uint8)).save(path)


def copy_suite(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst
