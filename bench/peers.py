"""The whole job against a peer (DESIGN §17): 24 frames of a 100k-triangle sphere (an OBJ
given in the scene) with a scrolling-UV layer, 1024², 4× MSAA, PNG frames on disk —

- ``texgen render`` (a whole process, as a user runs it), twice: with the default
  ``quality.frame_coherence: auto`` (this static view re-shades its frames from a visibility
  buffer, DESIGN §21) and with ``off`` (every frame drawn forward);
- a plain pyrender 0.1.45 script doing the same job: the UVs transformed in numpy each
  frame, the mesh rebuilt, a FLAT | RGBA render at its built-in 4× MSAA, Pillow PNG at
  level 1 (pyrender lives in a virtual environment this benchmark creates, once);
- a bare moderngl floor: the same draw with a hand-written shader into an RGBA8 4× MSAA
  target, resolved, read back and written with fpng.

Runs alternate; medians of ``--runs``. Wall and CPU seconds (user + system of the process
and its children), and the per-frame marginal cost from a 24- and a 4-frame run.

    .venv/bin/python bench/peers.py [--runs 3] [--frames 24] [--venv ~/.cache/texgen/pyrender]
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SIDE = 1024
SUBDIVISIONS = 40  # 64 s² = 102400 triangles
SCROLL = (0.1, 0.0)
EYE = (0.0, 0.6, 3.0)

TEXGEN = "texgen render (frame_coherence auto)"
TEXGEN_OFF = "texgen render (frame_coherence off)"

PYRENDER = r"""
import math, os, sys
os.environ["PYOPENGL_PLATFORM"] = "egl"
import numpy as np, trimesh, pyrender
from PIL import Image
obj, tex_path, out = sys.argv[1:4]
frames, side = int(sys.argv[4]), int(sys.argv[5])
mesh = trimesh.load(obj, process=False, force="mesh")
uv0 = np.asarray(mesh.visual.uv, dtype=np.float64)
image = Image.open(tex_path).convert("RGBA")
scene = pyrender.Scene(bg_color=[0, 0, 0, 0], ambient_light=[1.0, 1.0, 1.0])
eye = np.array([0.0, 0.6, 3.0]); f = -eye / np.linalg.norm(eye)
r = np.cross(f, [0, 1, 0]); r /= np.linalg.norm(r); u = np.cross(r, f)
pose = np.eye(4); pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = r, u, -f, eye
camera = pyrender.PerspectiveCamera(yfov=math.radians(45), aspectRatio=1.0, znear=0.1, zfar=100)
scene.add(camera, pose=pose)
renderer = pyrender.OffscreenRenderer(side, side)
flags = pyrender.RenderFlags.FLAT | pyrender.RenderFlags.RGBA
for k in range(frames):
    t = k / 24
    uv = uv0 + np.array([0.1 * t, 0.0])
    visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
    m = trimesh.Trimesh(mesh.vertices, mesh.faces, visual=visual, process=False)
    node = scene.add(pyrender.Mesh.from_trimesh(m))
    color, _ = renderer.render(scene, flags=flags)
    scene.remove_node(node)
    Image.fromarray(color).save(os.path.join(out, f"frame_{k:04d}.png"), compress_level=1)
renderer.delete()
"""


def make_inputs(
    root: Path, subdivisions: int = SUBDIVISIONS, side: int = SIDE, texture: int = 1024
) -> tuple[Path, Path, dict[str, Any]]:
    """The OBJ of the sphere, the texture PNG, and Texgen's scene naming both."""
    import trimesh

    from renderer import encode
    from renderer.meshes import builtin_mesh
    from renderer.textures import builtin_texture
    from schemas.mesh import BuiltinMesh
    from schemas.texture import BuiltinTexture

    m = builtin_mesh(BuiltinMesh(builtin="sphere", subdivisions=subdivisions))
    visual = trimesh.visual.TextureVisuals(uv=m.uvs)
    tm = trimesh.Trimesh(
        m.positions, m.indices, vertex_normals=m.normals, visual=visual, process=False
    )
    obj = root / "sphere.obj"
    obj.write_text(trimesh.exchange.obj.export_obj(tm, include_normals=True, include_texture=True))
    tex = builtin_texture(BuiltinTexture(builtin="uv-grid", size=texture))
    png = root / "grid.png"
    encode.write_png(png, tex.pixels[::-1].astype("float32"), bits=8, compression=6)
    scene = {
        "mesh": {"data": base64.b64encode(obj.read_bytes()).decode(), "format": "obj"},
        "camera": {"eye": list(EYE), "target": [0, 0, 0], "fov_y_deg": 45},
        "textures": {"grid": {"data": base64.b64encode(png.read_bytes()).decode()}},
        "layers": [
            {
                "effect": "matrix",
                "texture": "grid",
                "scroll_per_s": list(SCROLL),
                "combine": "replace",
            }
        ],
        "output": {"width": side, "height": side, "formats": ["png"], "texcoords": "none"},
        "quality": {"msaa": 4},
    }
    return obj, png, scene


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    with tempfile.TemporaryDirectory() as tmp:
        _, _, scene = make_inputs(Path(tmp), subdivisions=2, side=16, texture=16)
    return [("texgen's job", {**scene, "frames": {"count": 4, "fps": 24}}, None)]


def run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """Wall and CPU seconds of one process (and its children)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if done.returncode:
        raise RuntimeError(f"{cmd[:3]} failed: {done.stderr[-2000:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def pyrender_python(venv: Path) -> Path:
    py = venv / "bin" / "python"
    if not py.exists():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run(
            [str(py), "-m", "pip", "install", "-q", "pyrender==0.1.45", "pillow"], check=True
        )
    return py


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--short", type=int, default=4, help="frames of the marginal-cost run")
    ap.add_argument("--venv", type=Path, default=Path.home() / ".cache/texgen/pyrender-venv")
    ap.add_argument(
        "--without-pyrender",
        action="store_true",
        help="texgen and the moderngl floor only (no pyrender venv is made: a machine without"
        " the package index)",
    )
    args = ap.parse_args()
    py = None if args.without_pyrender else pyrender_python(args.venv)
    texgen = str(Path(sys.executable).with_name("texgen"))
    floor = str(Path(__file__).with_name("peers_floor.py"))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        obj, png, scene = make_inputs(root)
        peer = root / "peer.py"
        peer.write_text(PYRENDER)
        results: dict[str, dict[int, list[tuple[float, float]]]] = {}
        phases: dict[str, dict[str, float]] = {}

        def cmds(n: int, out: Path) -> dict[str, list[str]]:
            docs = {}
            for mode in ("auto", "off"):
                docs[mode] = doc = root / f"scene{n}_{mode}.json"
                quality = {**scene["quality"], "frame_coherence": mode}
                doc.write_text(
                    json.dumps({**scene, "quality": quality, "frames": {"count": n, "fps": 24}})
                )
            return {
                TEXGEN: [texgen, "render", str(docs["auto"]), "-o", str(out), "--quiet"],
                TEXGEN_OFF: [texgen, "render", str(docs["off"]), "-o", str(out), "--quiet"],
                **(
                    {}
                    if py is None
                    else {
                        "pyrender script": [
                            str(py),
                            str(peer),
                            str(obj),
                            str(png),
                            str(out),
                            str(n),
                            str(SIDE),
                        ]
                    }
                ),
                "bare moderngl floor": [
                    sys.executable,
                    floor,
                    str(obj),
                    str(png),
                    str(out),
                    str(n),
                    str(SIDE),
                ],
            }

        for _ in range(args.runs):
            for n in (args.frames, args.short):
                for name, cmd in cmds(n, root / "out").items():
                    (root / "out").mkdir(exist_ok=True)
                    results.setdefault(name, {}).setdefault(n, []).append(run(cmd))
                    report = root / "out" / "report.json"
                    if name in (TEXGEN, TEXGEN_OFF) and n == args.frames and report.exists():
                        phases[name] = json.loads(report.read_text())["timings_ms"]
                    for f in (root / "out").iterdir():
                        f.unlink()
    rows = {}
    for name, by_n in results.items():
        wall = statistics.median(w for w, _ in by_n[args.frames])
        cpu = statistics.median(c for _, c in by_n[args.frames])
        short = statistics.median(w for w, _ in by_n[args.short])
        rows[name] = (wall, cpu, (wall - short) / (args.frames - args.short) * 1e3)
    print(
        f"{args.frames} frames, {SIDE}², 102400 triangles, 4× MSAA, PNG; median of "
        f"{args.runs} alternating runs ({os.cpu_count()} cores):"
    )
    print("| job | wall s | CPU s | ms per extra frame |\n|---|---|---|---|")
    for name, (wall, cpu, marginal) in rows.items():
        print(f"| {name} | {wall:.2f} | {cpu:.2f} | {marginal:.0f} |")
    f = rows["bare moderngl floor"]
    for name in (TEXGEN, TEXGEN_OFF):
        t = rows[name]
        print(
            f"{name} vs the bare moderngl floor: {t[0] / f[0]:.2f}× its wall,"
            f" {t[1] / f[1]:.2f}× its CPU"
        )
    on, off = rows[TEXGEN], rows[TEXGEN_OFF]
    print(
        f"an extra frame re-shaded vs drawn forward: {on[2]:.0f} / {off[2]:.0f} ms ="
        f" {on[2] / off[2]:.2f} (target ≤ 0.25)"
    )
    for name in (TEXGEN, TEXGEN_OFF):
        print(
            f"{name}'s phases, last full run (ms; encode overlaps render): "
            + ", ".join(f"{k} {v:.0f}" for k, v in phases.get(name, {}).items())
        )
    if "pyrender script" not in rows:
        return
    p = rows["pyrender script"]
    for name in (TEXGEN, TEXGEN_OFF):
        t = rows[name]
        print(
            f"{name} vs pyrender: {p[0] / t[0]:.2f}× as fast, wall ratio {t[0] / p[0]:.2f}"
            f" (target ≥ 1.5×, ≤ 0.67), {t[1] / p[1]:.2f}× its CPU seconds (target ≤ 0.8×)"
        )
    print(
        f"the bare moderngl floor (the same draws, no texgen) vs pyrender: {p[0] / f[0]:.2f}× as"
        f" fast, {f[1] / p[1]:.2f}× its CPU: the most a moderngl renderer gets here"
    )


if __name__ == "__main__":
    main()
