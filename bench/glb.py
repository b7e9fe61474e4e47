"""scene.glb against texcoords.npz (DESIGN §15): the same 100k-vertex builtin sphere
(subdivisions 56: 101,025 vertices) with a matrix, a projector and a sphere-map layer, each
file written from the same computed coordinates, in process; medians of alternating runs.

    .venv/bin/python bench/glb.py [--runs 5] [--subdivisions 56]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from renderer import export
from renderer.inputs import load_inputs
from schemas import parse_scene


def scene(subdivisions: int, frames: int) -> dict[str, object]:
    return {
        "mesh": {"builtin": "sphere", "subdivisions": subdivisions},
        "textures": {"t": {"builtin": "checker", "size": 256}},
        "layers": [
            {"effect": "matrix", "texture": "t", "rotate_deg": 20, "scroll_per_s": [0.1, 0]},
            {"effect": "projector", "texture": "t", "eye": [2, 2, 2], "target": [0, 0, 0]},
            {"effect": "sphere_map", "texture": "t", "mode": "reflection"},
        ],
        "frames": {"count": frames, "fps": 24},
        "output": {"formats": ["glb"], "texcoords": "npz"},
    }


def scenes(assets: Path) -> list[tuple[str, dict[str, object], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    return [(f"{frames} frames", scene(4, frames), None) for frames in (1, 24)]


def measure(subdivisions: int, frames: int, runs: int) -> tuple[int, float, list[float]]:
    """(vertices, coordinate ms, [glb ms, npz ms, glb MB, npz MB])."""
    s = parse_scene(scene(subdivisions, frames))
    inputs = load_inputs(s)
    times = s.times()
    t0 = time.perf_counter()
    coords = export.compute(list(s.layers), inputs.env, times, "f64")
    compute_ms = (time.perf_counter() - t0) * 1e3
    glb_s, npz_s = [], []
    with tempfile.TemporaryDirectory() as tmp:
        glb, npz = Path(tmp) / "scene.glb", Path(tmp) / "texcoords.npz"
        for _ in range(runs):
            t0 = time.perf_counter()
            export.write_glb(glb, s, inputs, coords)
            glb_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            export.write_npz(npz, inputs.mesh.positions, times, coords)
            npz_s.append(time.perf_counter() - t0)
        sizes = [glb.stat().st_size / 1e6, npz.stat().st_size / 1e6]
    ms = [statistics.median(glb_s) * 1e3, statistics.median(npz_s) * 1e3]
    return len(inputs.mesh.positions), compute_ms, ms + sizes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--subdivisions", type=int, default=56)
    args = ap.parse_args()
    rows = []
    for frames in (1, 24):
        n, compute_ms, (g, z, gmb, zmb) = measure(args.subdivisions, frames, args.runs)
        rows.append(f"| {frames} | {compute_ms:.0f} | {g:.0f} | {gmb:.1f} | {z:.0f} | {zmb:.1f} "
                    f"| {g / z:.2f}× |")  # fmt: skip
    print(f"{n} vertices, 3 layers (the matrix layer scrolls), median of {args.runs} alternating")
    print("runs, in process, both files from the same computed coordinates:")
    print("| frames | coordinates ms | scene.glb ms | MB | texcoords.npz ms | MB | glb / npz |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print("(the npz holds every frame of a moving layer; the glb holds frame 0 and the keys of")
    print("its texture transform)")


if __name__ == "__main__":
    main()
