"""The command line as a user types it: exit codes, messages, files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from renderer.cli import EXAMPLES


def texgen(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "renderer.cli", *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_schema_is_json_schema() -> None:
    out = texgen("schema")
    assert out.returncode == 0
    schema = json.loads(out.stdout)
    assert "mesh" in schema["properties"] and "layers" in schema["properties"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_are_valid_scenes(name: str) -> None:
    from schemas import parse_scene_json

    out = texgen("example", name)
    assert out.returncode == 0
    parse_scene_json(out.stdout)


def test_invalid_scene_exits_2_with_pointer_and_no_traceback(tmp_path: Path) -> None:
    out = texgen("render", "-", "-o", str(tmp_path), stdin='{"mesh": {"builtin": "cone"}}')
    assert out.returncode == 2
    assert "/mesh/builtin" in out.stderr and "Traceback" not in out.stderr


def test_missing_file_exits_2(tmp_path: Path) -> None:
    out = texgen("texcoords", str(tmp_path / "nope.json"), "-o", str(tmp_path / "x.npz"))
    assert out.returncode == 2 and "cannot read" in out.stderr


@pytest.mark.gl
def test_render_example_writes_frames_coords_report(tmp_path: Path) -> None:
    scene = tmp_path / "scene.json"
    scene.write_text(texgen("example", "matrix").stdout)
    out = texgen("render", str(scene), "-o", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    files = {p.name for p in (tmp_path / "out").iterdir()}
    assert {
        "frame_0000.png",
        "frame_0000.exr",
        "frame_0007.png",
        "texcoords.npz",
        "report.json",
    } <= files
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["frames"]["rendered"] == 8 and report["work"]["nonfinite_pixels"] == 0
    assert report["gl_renderer"]


def test_texcoords_command_matches_render_export(tmp_path: Path) -> None:
    scene = tmp_path / "scene.json"
    scene.write_text(texgen("example", "projector").stdout)
    out = texgen("texcoords", str(scene), "-o", str(tmp_path / "c.npz"))
    assert out.returncode == 0, out.stderr
    data = np.load(tmp_path / "c.npz")
    assert data["layer0"].shape[2] == 4 and data["layer0_valid"].dtype == bool
    assert data["positions"].dtype == np.float64


@pytest.mark.gl
def test_sweep_renders_each_combination_and_a_sheet(tmp_path: Path) -> None:
    from PIL import Image

    from renderer import sheet
    from renderer.sweep import split_values

    assert split_values('normal,[1,2],"a,b",{"x":[3,4]}') == [
        "normal",
        "[1,2]",
        '"a,b"',
        '{"x":[3,4]}',
    ]
    doc = {
        "mesh": {"builtin": "plane", "subdivisions": 2},
        "textures": {"t": {"builtin": "uv-grid", "size": 16}},
        "layers": [{"effect": "matrix", "texture": "t"}],
        "output": {"width": 24, "height": 16, "formats": ["exr"], "texcoords": "none"},
    }
    out = tmp_path / "sweep"
    run = texgen(
        "sweep", "-", "--vary", "/layers/0/rotate_deg=0,90,180",
        "--vary", "/layers/0/filter=nearest,linear", "-o", str(out), stdin=json.dumps(doc),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["columns"] == 2 and len(summary["cells"]) == 6
    assert summary["cells"][3]["label"] == 'rotate_deg=90, filter="linear"'
    for cell in summary["cells"]:
        assert {"frame_0000.png", "frame_0000.exr"} <= {
            p.name for p in (out / cell["folder"]).iterdir()
        }
    with Image.open(out / "sheet.png") as img:
        size = img.size
    assert size == (
        sheet.PAD + 2 * (24 + sheet.PAD),
        sheet.PAD + 3 * (16 + sheet.LABEL_H + sheet.PAD),
    )
    bad = texgen(
        "sweep", "-", "--vary", "/layers/5/strength=1", "-o", str(out), stdin=json.dumps(doc)
    )
    assert bad.returncode == 2 and "/vary/0/pointer" in bad.stderr
    assert texgen("sweep", "-", "--vary", "nothing", "-o", str(out), stdin="{}").returncode == 2


def test_convert_between_layouts(tmp_path: Path) -> None:
    """`texgen convert`: an equirect EXR to six cube faces and back, float64 in between,
    within bilinear's error of the smooth map it started from; a cube path without {face}
    and an unknown file type are bad input (exit 2)."""
    from renderer import envmaps
    from renderer.encode import read_image, write_exr

    h, w = 32, 64
    gy, gx = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
    d = envmaps.equirect_dir(gx / w, gy / h)
    img = np.concatenate([0.5 + 0.4 * d, np.ones((h, w, 1))], axis=-1)
    src = tmp_path / "pano.exr"
    write_exr(src, img[::-1].astype(np.float32), pixel_type="float")  # files: top row first
    faces = str(tmp_path / "sky_{face}.exr")
    r = texgen("convert", str(src), "-o", faces, "--from", "equirect", "--to", "cube",
               "--size", "24", "--float")  # fmt: skip
    assert r.returncode == 0, r.stderr
    for f in ("px", "nx", "py", "ny", "pz", "nz"):
        assert read_image(Path(faces.replace("{face}", f))).shape == (24, 24, 4)
    back = tmp_path / "back.exr"
    r = texgen("convert", faces, "-o", str(back), "--from", "cube", "--to", "equirect",
               "--size", "32", "--float")  # fmt: skip
    assert r.returncode == 0, r.stderr
    got = read_image(back)[::-1]
    assert got.shape == (32, 64, 4)
    assert np.abs(got - img).max() < 5e-3
    r = texgen("convert", str(src), "-o", str(tmp_path / "x.exr"), "--from", "equirect",
               "--to", "cube")  # fmt: skip
    assert r.returncode == 2 and "{face}" in r.stderr
    r = texgen("convert", str(src), "-o", str(tmp_path / "x.tga"), "--from", "equirect",
               "--to", "sphere")  # fmt: skip
    assert r.returncode == 2 and ".png or .exr" in r.stderr
    r = texgen("convert", str(tmp_path / "none.exr"), "-o", str(back), "--from", "equirect",
               "--to", "sphere")  # fmt: skip
    assert r.returncode == 2 and "cannot read" in r.stderr
