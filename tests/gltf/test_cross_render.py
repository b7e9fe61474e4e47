"""three.js renders Texgen's glb as Texgen renders the scene (DESIGN §15): for single-layer
``replace`` scenes, PSNR ≥ 30 dB between three.js' frame from the glb's camera and Texgen's own
frame, over the pixels both cover less a one-pixel silhouette band. Breaking the rotation
direction, the v flip or the offset, once each, drops it below (the test can fail)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import renderer.export.glb as glb
import renderer.export.glb.meshes as glb_meshes
from renderer import example_scenes
from renderer.render import render_scene
from schemas.scene import parse_scene
from tests.gltf.conftest import Render, Validate, assert_valid
from tests.gltf.scenes import MATRIX, SCROLL, SIZE, SPHERE, psnr, read_rgba8, spot_scene

TARGET_DB = 30.0


def texgen_frame(path: Path, k: int = 0) -> np.ndarray:
    return read_rgba8(path / f"frame_{k:04d}.png")


def render_both(
    scene: dict[str, Any], tmp: Path, three: Render, frame: int = 0
) -> tuple[float, int, Path]:
    s = parse_scene(scene)
    render_scene(s, tmp)
    theirs = three(tmp / "scene.glb", SIZE, SIZE, s.times()[frame] - min(s.times()[0], 0.0))
    db, n = psnr(texgen_frame(tmp, frame), theirs)
    return db, n, tmp / "scene.glb"


def test_rotated_scaled_offset_matrix(
    assets: Path, tmp_path: Path, three: Render, validate: Validate
) -> None:
    db, n, path = render_both(spot_scene(assets, MATRIX), tmp_path, three)
    assert_valid(validate(path))
    assert n > SIZE * SIZE // 8, "the mesh should cover a good part of the frame"
    assert db >= TARGET_DB, f"{db:.1f} dB over {n} pixels"


def test_animated_matrix_at_a_later_frame(
    assets: Path, tmp_path: Path, three: Render, validate: Validate
) -> None:
    scene = spot_scene(assets, SCROLL, frames={"count": 4, "fps": 2})
    db, n, path = render_both(scene, tmp_path, three, frame=3)
    assert_valid(validate(path))
    assert db >= TARGET_DB, f"frame 3: {db:.1f} dB over {n} pixels"
    # and the motion is really there: three.js at time 0 is not Texgen's frame 3
    still = three(path, SIZE, SIZE, 0.0)
    assert psnr(texgen_frame(tmp_path, 3), still)[0] < TARGET_DB


def test_baked_sphere_map(assets: Path, tmp_path: Path, three: Render, validate: Validate) -> None:
    db, n, path = render_both(spot_scene(assets, SPHERE), tmp_path, three)
    assert_valid(validate(path))
    assert db >= TARGET_DB, f"{db:.1f} dB over {n} pixels"


def _negated_rotation(a: np.ndarray, pointer: str = "") -> dict[str, Any]:
    out = REAL_TRANSFORM(a)
    out["rotation"] = -out["rotation"]
    return out


def _no_flip(a: np.ndarray, pointer: str = "") -> dict[str, Any]:
    """The GL matrix's own offset, not F · A · F's."""
    out = REAL_TRANSFORM(a)
    out["offset"] = [float(a[0, 2]), float(a[1, 2])]
    return out


def _no_offset(a: np.ndarray, pointer: str = "") -> dict[str, Any]:
    out = REAL_TRANSFORM(a)
    out.pop("offset")
    return out


def _unflipped_uv(st: np.ndarray, *where: str) -> np.ndarray:
    return np.ascontiguousarray(st, dtype=np.float32)


REAL_TRANSFORM = glb.texture_transform


@pytest.mark.parametrize(
    "break_it",
    [
        pytest.param((glb, "texture_transform", _negated_rotation), id="rotation-direction"),
        pytest.param((glb, "texture_transform", _no_flip), id="offset-not-flipped"),
        pytest.param((glb, "texture_transform", _no_offset), id="offset-dropped"),
        pytest.param((glb_meshes, "gltf_uv", _unflipped_uv), id="v-not-flipped"),
    ],
)
def test_a_wrong_conversion_is_caught(
    assets: Path,
    tmp_path: Path,
    three: Render,
    monkeypatch: pytest.MonkeyPatch,
    break_it: tuple[Any, str, Any],
) -> None:
    module, name, wrong = break_it
    monkeypatch.setattr(module, name, wrong)
    db, _n, _ = render_both(spot_scene(assets, MATRIX), tmp_path, three)
    assert db < TARGET_DB, f"broken {name} still gives {db:.1f} dB: the test cannot catch it"


def test_the_matrix_example_plays_in_a_viewer(tmp_path: Path, three: Render) -> None:
    """``texgen example matrix`` with glb: its scroll and rotation, through
    KHR_animation_pointer, at a later frame (DESIGN §15's "done when")."""
    doc = json.loads(example_scenes.text("matrix"))
    doc["output"] = {**doc["output"], "width": SIZE, "height": SIZE, "formats": ["png", "glb"]}
    doc["quality"] = {"msaa": 0}
    db, n, _ = render_both(doc, tmp_path, three, frame=5)
    assert db >= TARGET_DB, f"frame 5: {db:.1f} dB over {n} pixels"


def test_turntable_camera_at_a_later_frame(assets: Path, tmp_path: Path, three: Render) -> None:
    """A turntable is the camera node's animation: three.js at the key time of frame 2 (frame
    / fps: the frames share one time) sees what Texgen's frame 2 shows."""
    doc = spot_scene(assets, MATRIX)
    doc["camera"] = {**doc["camera"], "orbit": {"frames": 4}}
    s = parse_scene(doc)
    render_scene(s, tmp_path)
    theirs = three(tmp_path / "scene.glb", SIZE, SIZE, 2 / s.fps())
    db, n = psnr(texgen_frame(tmp_path, 2), theirs)
    assert n > SIZE * SIZE // 8 and db >= TARGET_DB, f"frame 2: {db:.1f} dB over {n} pixels"
    assert psnr(texgen_frame(tmp_path, 0), theirs)[0] < TARGET_DB  # the camera did move


PROJECTOR = {
    "effect": "projector",
    "texture": "pisa",
    "eye": [1.2, 1.0, 1.6],
    "target": [0, 0.1, 0],
    "fov_y_deg": 35,
    "filter": "linear",
    "occlusion": {"mode": "depth", "resolution": 512},
}


def projector_bake_scene(assets: Path) -> dict[str, Any]:
    doc = spot_scene(assets, PROJECTOR)
    doc["output"]["bake"] = [{"layer": 0, "size": 1024, "padding": 8}]
    doc["quality"] = {"msaa": 0, "texgen_stage": "fragment"}
    return doc


def test_projector_bake(assets: Path, tmp_path: Path, three: Render, validate: Validate) -> None:
    """A projector (occluding) baked into spot's uvs: the glb's material samples the bake on
    TEXCOORD_0, and three.js' frame agrees with Texgen's (where the projection shows;
    measured 39.0 dB over 5344 pixels; the same bake upside down: 13.6 dB)."""
    db, n, path = render_both(projector_bake_scene(assets), tmp_path, three)
    assert_valid(validate(path))
    doc = json.loads(glb_json(path))
    layer = doc["extras"]["texgen"]["layers"][0]["gltf"]
    assert layer["as"] == "_TEXGEN_STRQ_0" and layer["bake"]["as"] == "baseColorTexture"
    info = doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
    assert info["index"] == layer["bake"]["texture"] and info.get("texCoord", 0) == 0
    assert n > SIZE * SIZE // 20, "the projection should cover part of the frame"
    assert db >= TARGET_DB, f"{db:.1f} dB over {n} pixels"


def test_an_upside_down_bake_is_caught(
    assets: Path, tmp_path: Path, three: Render, monkeypatch: pytest.MonkeyPatch
) -> None:
    import renderer.bake

    real = renderer.bake.dilate
    monkeypatch.setattr(renderer.bake, "dilate", lambda c, m, p: real(c, m, p)[::-1])
    db, _n, _ = render_both(projector_bake_scene(assets), tmp_path, three)
    assert db < TARGET_DB, f"a flipped bake still gives {db:.1f} dB: the test cannot catch it"


def glb_json(path: Path) -> str:
    data = path.read_bytes()
    length = int(np.frombuffer(data[12:16], dtype="<u4")[0])
    return data[20 : 20 + length].decode()
