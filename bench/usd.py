"""scene.usdz against scene.glb and texcoords.npz (DESIGN §26): bench/glb.py's 100k-vertex
builtin sphere (subdivisions 56: 101,025 vertices) with a matrix, a projector and a sphere-map
layer, each file written from the same computed coordinates, in process; medians of
alternating runs. A second row set orbits the camera (24 frames): the sphere map's primvar is
then time-sampled per frame in the usdz (the glb keeps frame 0's).

    .venv/bin/python bench/usd.py [--runs 5] [--subdivisions 56]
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


def scene(subdivisions: int, frames: int, orbit: bool) -> dict[str, Any]:
    camera: dict[str, Any] = {"eye": [0, 0.5, 3]}
    if orbit:
        camera["orbit"] = {"frames": frames}
    return {
        "mesh": {"builtin": "sphere", "subdivisions": subdivisions},
        "camera": camera,
        "textures": {"t": {"builtin": "checker", "size": 256}},
        "layers": [
            {"effect": "matrix", "texture": "t", "rotate_deg": 20, "scroll_per_s": [0.1, 0]},
            {"effect": "projector", "texture": "t", "eye": [2, 2, 2], "target": [0, 0, 0]},
            {"effect": "sphere_map", "texture": "t", "mode": "reflection"},
        ],
        "frames": {"times": [0.0]} if orbit else {"count": frames, "fps": 24},
        "output": {"formats": ["usdz", "glb"], "texcoords": "npz"},
    }


CASES = [("1 frame", 1, False), ("24 frames", 24, False), ("turntable, 24 frames", 24, True)]


def scenes(assets: Path) -> list[tuple[str, dict[str, object], Any]]:
    """Every scene this benchmark builds, at a small size, by the builder ``main`` uses
    (tests/unit/test_bench_scenes.py validates each)."""
    return [(label, scene(4, frames, orbit), None) for label, frames, orbit in CASES]


def measure(subdivisions: int, frames: int, orbit: bool, runs: int) -> tuple[int, list[float]]:
    """(vertices, [usdz ms, glb ms, npz ms, usdz MB, glb MB, npz MB])."""
    s = parse_scene(scene(subdivisions, frames, orbit))
    inputs = load_inputs(s)
    times = s.times()
    env_at = inputs.env_at if orbit else None
    coords = export.compute(list(s.layers), inputs.env, times, "f64", env_at=env_at)
    spent: list[list[float]] = [[], [], []]
    with tempfile.TemporaryDirectory() as tmp:
        paths = [Path(tmp) / n for n in ("scene.usdz", "scene.glb", "texcoords.npz")]
        writers = [
            lambda: export.write_usd(paths[0], s, inputs, coords),
            lambda: export.write_glb(paths[1], s, inputs, coords),
            lambda: export.write_npz(paths[2], inputs.mesh.positions, times, coords),
        ]
        for _ in range(runs):
            for k, write in enumerate(writers):
                t0 = time.perf_counter()
                write()
                spent[k].append(time.perf_counter() - t0)
        sizes = [p.stat().st_size / 1e6 for p in paths]
    return len(inputs.mesh.positions), [statistics.median(v) * 1e3 for v in spent] + sizes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--subdivisions", type=int, default=56)
    args = ap.parse_args()
    rows = []
    n = 0
    for label, frames, orbit in CASES:
        n, (u, g, z, umb, gmb, zmb) = measure(args.subdivisions, frames, orbit, args.runs)
        rows.append(f"| {label} | {u:.0f} | {umb:.1f} | {g:.0f} | {gmb:.1f} | {z:.0f} | {zmb:.1f} "
                    f"| {u / g:.2f}× |")  # fmt: skip
    print(f"{n} vertices, 3 layers (the matrix layer scrolls), median of {args.runs} alternating")
    print("runs, in process, every file from the same computed coordinates:")
    print("| case | scene.usdz ms | MB | scene.glb ms | MB | texcoords.npz ms | MB | usdz / glb |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
