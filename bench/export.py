"""The coordinate export against a plain numpy script (DESIGN §17): ``texgen texcoords`` of a
1.28M-vertex builtin sphere (subdivisions 200) with a matrix, a projector and a sphere-map
layer, as a whole process, beside a script that builds the same sphere, computes the same
three layers in float64 and writes them with ``np.savez``. Alternating runs, medians.

    .venv/bin/python bench/export.py [--runs 3] [--subdivisions 200]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

TEXGEN = Path(sys.executable).with_name("texgen")


def scene(subdivisions: int) -> dict[str, object]:
    return {
        "mesh": {"builtin": "sphere", "subdivisions": subdivisions},
        "textures": {"t": {"builtin": "checker", "size": 64}},
        "layers": [
            {"effect": "matrix", "texture": "t", "scroll_per_s": [0.1, 0]},
            {"effect": "projector", "texture": "t", "eye": [2, 2, 2], "target": [0, 0, 0]},
            {"effect": "sphere_map", "texture": "t", "mode": "reflection"},
        ],
        "output": {"texcoords": "npz"},
    }


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    return [("three layers", scene(4), None)]


# The peer: what a user would write by hand with numpy alone (the same sphere, camera at
# (0, 0, 3) looking at the origin, projector at (2, 2, 2), the three layers, np.savez).
PEER = r"""
import math, sys
import numpy as np
s = int(sys.argv[1]); out = sys.argv[2]
nu, nv = 8 * s, 4 * s
u, v = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1))
u, v = u.ravel(), v.ravel()
phi, theta = 2 * math.pi * u, math.pi * v
pos = np.stack([np.sin(theta) * np.sin(phi), -np.cos(theta), np.sin(theta) * np.cos(phi)], 1)
nrm = pos / np.linalg.norm(pos, axis=1, keepdims=True)
uv = np.stack([u, v], 1)

def look_at(eye, target, up):
    eye, target, up = (np.asarray(x, float) for x in (eye, target, up))
    f = target - eye; f /= np.linalg.norm(f)
    r = np.cross(f, up); r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4); m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m

def perspective(fov, aspect, near, far):
    f = 1 / math.tan(math.radians(fov) / 2)
    m = np.zeros((4, 4)); m[0, 0] = f / aspect; m[1, 1] = f
    m[2, 2] = (far + near) / (near - far); m[2, 3] = 2 * far * near / (near - far); m[3, 2] = -1
    return m

ph = np.hstack([pos, np.ones((len(pos), 1))])
a = np.eye(3); a[0, 2] = 0.0  # scroll at t = 0
layer0 = uv @ a[:2, :2].T + a[:2, 2]
bias = np.array([[.5, 0, 0, .5], [0, .5, 0, .5], [0, 0, .5, .5], [0, 0, 0, 1]])
lv = look_at([2, 2, 2], [0, 0, 0], [0, 1, 0])
stq = ph @ (bias @ perspective(30, 1, 0.1, 100) @ lv).T
to_eye = -(ph @ lv.T)[:, :3]; to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
n_l = nrm @ lv[:3, :3].T
valid1 = (stq[:, 3] > 1e-6) & (np.einsum("ij,ij->i", n_l, to_eye) > 0)
view = look_at([0, 0, 3], [0, 0, 0], [0, 1, 0])
pe = (ph @ view.T)[:, :3]
ue = pe / np.linalg.norm(pe, axis=1, keepdims=True)
ne = nrm @ view[:3, :3].T
r = ue - 2 * ne * np.einsum("ij,ij->i", ne, ue)[:, None]
m = 2 * np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2 + (r[:, 2] + 1) ** 2)
layer2 = r[:, :2] / m[:, None] + 0.5
ones = np.ones((1, len(pos)), bool)
np.savez(out, positions=pos, times=np.zeros(1), layer0=layer0[None], layer0_valid=ones,
         layer1=stq[None], layer1_valid=valid1[None],
         layer2=layer2[None], layer2_valid=(m >= 1e-6)[None])
"""


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--subdivisions", type=int, default=200)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        scene_path = root / "scene.json"
        scene_path.write_text(json.dumps(scene(args.subdivisions)))
        peer = root / "peer.py"
        peer.write_text(PEER)
        ours, theirs = [], []
        a_npz, b_npz = root / "a.npz", root / "b.npz"
        for _ in range(args.runs):
            ours.append(timed([str(TEXGEN), "texcoords", str(scene_path), "-o", str(a_npz)]))
            theirs.append(timed([sys.executable, str(peer), str(args.subdivisions), str(b_npz)]))
        size_a = a_npz.stat().st_size
        size_b = b_npz.stat().st_size
    n = (8 * args.subdivisions + 1) * (4 * args.subdivisions + 1)
    a, b = statistics.median(ours), statistics.median(theirs)
    print(f"Coordinate export, {n} vertices, 3 layers, whole processes, median of {args.runs}:")
    print("| | wall s | file MB |\n|---|---|---|")
    print(f"| texgen texcoords | {a:.2f} | {size_a / 1e6:.1f} |")
    print(f"| plain numpy + np.savez | {b:.2f} | {size_b / 1e6:.1f} |")
    print(f"ratio {a / b:.2f}× (target ≤ 2×)")


if __name__ == "__main__":
    main()
