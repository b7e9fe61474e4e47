"""An independent renderer (DESIGN §26): Blender's ``bpy`` imports the usdz and renders frame
0 with Cycles from the USD camera (``tools/usd/blender_render.py``); for a single static
matrix layer (rotated, non-uniformly scaled, offset; ``replace``) its pixels agree with
Texgen's frame, and the same with the rotation negated does not.

Opt-in: bpy (PyPI, ≈ 1 GB, Python 3.11) runs in this interpreter where it is installed, or
in the Python ``TEXGEN_BLENDER_PYTHON`` names; skipped without either, a failure instead with
``TEXGEN_REQUIRE_BLENDER`` set."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from renderer.render import render_scene
from schemas.scene import parse_scene
from tests.gltf.scenes import MATRIX, SIZE, psnr, read_rgba8, spot_scene

SCRIPT = Path(__file__).resolve().parents[2] / "tools" / "usd" / "blender_render.py"
AGREE_DB = 30.0


def blender_python() -> str:
    """The Python that has bpy, or a skip (a failure with TEXGEN_REQUIRE_BLENDER)."""
    named = os.environ.get("TEXGEN_BLENDER_PYTHON")
    if named:
        return named
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable
    message = "bpy is not installed (pip install bpy, or TEXGEN_BLENDER_PYTHON=…/python)"
    if os.environ.get("TEXGEN_REQUIRE_BLENDER"):
        pytest.fail(message)
    pytest.skip(message)


def blender(python: str, usdz: Path, out: Path) -> Any:
    subprocess.run(
        [python, str(SCRIPT), str(usdz), str(out), str(SIZE), str(SIZE), "32"],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    return read_rgba8(out)


def test_blender_renders_the_usdz_as_texgen_does(assets: Path, tmp_path: Path) -> None:
    python = blender_python()
    layer = {**MATRIX, "filter": "linear"}  # Cycles samples without mip levels
    doc = spot_scene(assets, layer)
    doc["output"] = {**doc["output"], "formats": ["png", "usdz"]}
    render_scene(parse_scene(doc), tmp_path / "right")
    texgen = read_rgba8(tmp_path / "right" / "frame_0000.png")
    got = blender(python, tmp_path / "right" / "scene.usdz", tmp_path / "right.png")
    db, pixels = psnr(texgen, got)
    assert pixels > SIZE * SIZE // 5 and db >= AGREE_DB, f"{db:.1f} dB over {pixels} pixels"
    wrong = spot_scene(assets, {**layer, "rotate_deg": -layer["rotate_deg"]})
    wrong["output"] = {**wrong["output"], "formats": ["usdz"]}
    render_scene(parse_scene(wrong), tmp_path / "wrong")
    negated = blender(python, tmp_path / "wrong" / "scene.usdz", tmp_path / "wrong.png")
    db_wrong, _ = psnr(texgen, negated)
    assert db_wrong < AGREE_DB - 8, f"the rotation negated: {db_wrong:.1f} dB"
