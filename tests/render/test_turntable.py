"""Turntables (DESIGN §16): ``camera.orbit`` moves the eye each frame, and animated WebP / GIF
hold every frame in one file."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer.render import render_scene
from schemas import Limits, SceneError, parse_scene

pytestmark = pytest.mark.gl

ORBIT = {"frames": 6, "elevation_deg": 25, "distance": 3.5, "start_deg": 10}


def doc(**camera: Any) -> dict[str, Any]:
    return {
        "mesh": {"builtin": "torus", "subdivisions": 4},
        "textures": {"g": {"builtin": "uv-grid", "size": 32}},
        "camera": {"eye": [0, 1, 3], "target": [0.1, 0, 0], **camera},
        "layers": [
            {"effect": "sphere_map", "texture": "g", "mode": "reflection"},
            {
                "effect": "projector",
                "texture": "g",
                "eye": [2, 2, 2],
                "target": [0, 0, 0],
                "combine": "add",
            },
            {"effect": "matrix", "texture": "g", "combine": "mix", "strength": 0.3},
        ],
        "output": {"width": 40, "height": 32, "formats": ["png", "webp", "gif"]},
    }


def pixels(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"))


def test_each_frame_is_the_scene_seen_from_that_frames_eye(tmp_path: Path) -> None:
    scene = parse_scene(doc(orbit=ORBIT))
    report = render_scene(scene, tmp_path / "orbit")
    assert report["frames"] == {"requested": 6, "rendered": 6, "reused": 0}
    coords = np.load(tmp_path / "orbit" / "texcoords.npz")
    frames = []
    for k in range(6):
        eye = scene.camera.eye_at(k)  # type: ignore[union-attr]
        r = np.hypot(eye[0] - 0.1, eye[2])
        assert np.hypot(r, eye[1]) == pytest.approx(3.5)
        assert np.degrees(np.arctan2(eye[1], r)) == pytest.approx(25)
        still = copy.deepcopy(doc(eye=list(eye)))
        render_scene(parse_scene(still), tmp_path / f"still{k}")
        got = pixels(tmp_path / "orbit" / f"frame_{k:04d}.png")
        assert np.array_equal(got, pixels(tmp_path / f"still{k}" / "frame_0000.png")), k
        frames.append(got)
        plain = np.load(tmp_path / f"still{k}" / "texcoords.npz")
        # the sphere map reads the view: one slice per frame; the projector and the uv
        # matrix do not: one slice
        np.testing.assert_array_equal(coords["layer0"][k], plain["layer0"][0])
        np.testing.assert_array_equal(coords["layer1"][0], plain["layer1"][0])
    assert coords["layer0"].shape[0] == 6 and coords["layer1"].shape[0] == 1
    assert coords["layer2"].shape[0] == 1
    assert len({f.tobytes() for f in frames}) == 6


def test_animated_files_hold_every_frame(tmp_path: Path) -> None:
    d = doc(orbit={"frames": 4})
    d["frames"] = {"count": 4, "fps": 10}
    d["layers"][2]["scroll_per_s"] = [0.5, 0]  # the layers animate while the camera turns
    report = render_scene(parse_scene(d), tmp_path)
    assert "frames.webp" in report["files"] and "frames.gif" in report["files"]
    with Image.open(tmp_path / "frames.webp") as webp:
        assert webp.n_frames == 4
        for k in range(4):
            webp.seek(k)
            # lossless: the PNG frames' pixels exactly
            png = pixels(tmp_path / f"frame_{k:04d}.png")
            assert np.array_equal(np.asarray(webp.convert("RGBA")), png), k
    with Image.open(tmp_path / "frames.gif") as gif:
        assert gif.n_frames == 4 and gif.info["duration"] == 100  # 10 fps
        gif.seek(2)
        rgb = np.asarray(gif.convert("RGBA")).astype(int)[..., :3]
        png = pixels(tmp_path / "frame_0002.png").astype(int)[..., :3]
        assert np.abs(rgb - png).mean() < 12  # 256 colours a frame


def test_a_static_scene_animates_its_one_frame(tmp_path: Path) -> None:
    """Rendered once and reused: no per-frame files were asked for, the animation has it —
    every frame of it is, pixel for pixel, the PNG of a one-frame render of the scene."""
    d = doc()
    d["frames"] = {"times": [0, 1, 2]}
    d["output"]["formats"] = ["webp"]
    report = render_scene(parse_scene(d), tmp_path / "anim")
    assert report["frames"]["rendered"] == 1
    assert not any(name.startswith("frame_") for name in report["files"])
    one = doc()
    one["output"]["formats"] = ["png"]
    render_scene(parse_scene(one), tmp_path / "one")
    still = pixels(tmp_path / "one" / "frame_0000.png")
    assert still[..., 3].any() and len(np.unique(still.reshape(-1, 4), axis=0)) > 8  # drawn
    with Image.open(tmp_path / "anim" / "frames.webp") as webp:
        # identical frames are stored once, lasting their summed duration (libwebp's
        # animation encoder does this): the first frame is the rendered one
        assert webp.n_frames in (1, 3)
        for k in range(webp.n_frames):
            webp.seek(k)
            assert np.array_equal(np.asarray(webp.convert("RGBA")), still), k  # lossless


@pytest.mark.parametrize(
    ("camera", "frames", "pointer"),
    [
        ({"orbit": {"frames": 4}}, {"count": 3}, "/camera/orbit/frames"),
        ({"orbit": {"frames": 9}}, None, "/camera/orbit/frames"),
        ({"orbit": {"frames": 4, "elevation_deg": 90}}, None, "/camera/orbit/elevation_deg"),
        (
            {"eye": [1.7e308, 0, 0], "target": [-1.7e308, 0, 0], "orbit": {"frames": 4}},
            None,
            "/camera/orbit",
        ),
        (
            {"eye": [0, 0, 3], "target": [0, 0, 0], "up": [1, 0, 0], "orbit": {"frames": 4}},
            None,
            "/camera/orbit",
        ),
    ],
)
def test_orbit_errors_name_their_field(
    camera: dict[str, Any], frames: dict[str, Any] | None, pointer: str
) -> None:
    d = doc(**camera)
    if frames:
        d["frames"] = frames
    with pytest.raises(SceneError) as err:
        parse_scene(d, Limits(frames=8))
    assert pointer in [e.pointer for e in err.value.errors], err.value
