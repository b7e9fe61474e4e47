"""What issue 12's projector features cost (DESIGN §13–§14), as tables:

1. frame cost with occlusion (the depth pass's lookup, nearest / pcf3 / pcf5) against without,
   at 1024², for the bunny and a ~100k-triangle sphere; and the once-per-job depth pass;
2. the coordinate export's ray cast (float64, embree): the bunny and a ~1M-vertex sphere;
3. bakes at 1024² and 4096² (draw, read-back, gutter fill, file), and xatlas's unwrap.

    .venv/bin/python bench/projectors.py [--size 1024] [--runs 5] [--assets DIR]
"""

from __future__ import annotations

import argparse
import base64
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench.occlusion import job_costs
from renderer.gl.context import get_context, renderer_string
from renderer.inputs import load_inputs
from schemas import Limits, parse_scene

DEFAULT_ASSETS = Path(__file__).resolve().parent.parent.parent / "shared" / "assets"
LIMITS = Limits(vertices=4_000_000, triangles=8_000_000, builtin_subdivisions=400)


def projector(occlusion: Any) -> dict[str, Any]:
    return {
        "effect": "projector", "texture": "t", "eye": [1.2, 1.6, 1.8], "target": [0, 0, 0],
        "fov_y_deg": 40, "occlusion": occlusion, "filter": "linear",
    }  # fmt: skip


def meshes(assets: Path) -> dict[str, dict[str, Any]]:
    bunny = base64.b64encode((assets / "meshes" / "stanford-bunny.obj").read_bytes()).decode()
    return {
        "bunny (69k triangles)": {
            "mesh": {"data": bunny, "format": "obj"},
            "model": {"scale": [11, 11, 11], "translate": [0.2, -1.1, 0]},
        },
        "sphere (102k triangles)": {"mesh": {"builtin": "sphere", "subdivisions": 40}},
    }


def doc(mesh: dict[str, Any], layer: dict[str, Any], size: int, **out: Any) -> dict[str, Any]:
    return {
        **mesh,
        "camera": {"eye": [0.0, 0.4, 2.8], "target": [0, 0, 0], "fov_y_deg": 45},
        "textures": {"t": {"builtin": "uv-grid", "size": 1024}},
        "layers": [layer],
        "output": {"width": size, "height": size, "formats": ["png"], **out},
        "quality": {"msaa": 4},
    }


FRAME_OCCLUSIONS: list[tuple[str, Any]] = [
    ("none", "none"),
    ("depth 2048², nearest", {"mode": "depth", "filter": "nearest"}),
    ("depth 2048², pcf3", {"mode": "depth", "filter": "pcf3"}),
    ("depth 2048², pcf5", {"mode": "depth", "filter": "pcf5"}),
    ("depth 4096², pcf3", {"mode": "depth", "resolution": 4096}),
]
RAY_OCCLUSIONS: list[Any] = ["none", {"mode": "depth"}]
BAKES = ((1024, "png"), (4096, "png"), (4096, "exr"))


def ray_meshes(assets: Path) -> dict[str, dict[str, Any]]:
    return {
        **meshes(assets),
        "sphere (1.0M vertices)": {"mesh": {"builtin": "sphere", "subdivisions": 177}},
    }


def bake_meshes(assets: Path) -> dict[str, dict[str, Any]]:
    spot = base64.b64encode((assets / "meshes" / "spot.obj").read_bytes()).decode()
    return {
        "spot (uvs of its own, 5.9k triangles)": {"mesh": {"data": spot, "format": "obj"}},
        "sphere (102k triangles)": meshes(assets)["sphere (102k triangles)"],
    }


def bake_doc(mesh: dict[str, Any], size: int, fmt: str) -> dict[str, Any]:
    bake = [{"layer": 0, "size": size, "format": fmt}]
    return doc(mesh, projector({"mode": "depth"}), 64, formats=[], bake=bake)


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Limits | None]]:
    """Every scene this benchmark builds, at a small size, by the builders the tables use:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    out: list[tuple[str, dict[str, Any], Limits | None]] = []
    for name, mesh in meshes(assets).items():
        out += [(f"{name}, {label}", doc(mesh, projector(occ), 16), LIMITS)
                for label, occ in FRAME_OCCLUSIONS]  # fmt: skip
    for name, mesh in ray_meshes(assets).items():
        out += [(f"{name}, ray cast", doc(mesh, projector(occ), 64), LIMITS)
                for occ in RAY_OCCLUSIONS]  # fmt: skip
    for name, mesh in bake_meshes(assets).items():
        out += [(f"{name}, bake {size}² {fmt}", bake_doc(mesh, size, fmt), LIMITS)
                for size, fmt in BAKES]  # fmt: skip
    return out


def frame_costs(assets: Path, size: int, runs: int) -> list[str]:
    rows = [
        "| mesh | occlusion | ms / frame | × without | depth pass + set-up ms |",
        "|---|---|---|---|---|",
    ]
    for name, mesh in meshes(assets).items():
        base_ms = None
        for label, occ in FRAME_OCCLUSIONS:
            scene = parse_scene(doc(mesh, projector(occ), size), LIMITS)
            inputs = load_inputs(scene, LIMITS)
            ms, setup, _ = job_costs(scene, inputs.env, runs)
            base_ms = base_ms or ms
            rows.append(f"| {name} | {label} | {ms:.1f} | {ms / base_ms:.2f} | {setup:.1f} |")
            print(rows[-1], file=sys.stderr)
    return rows


def ray_casts(assets: Path) -> list[str]:
    from renderer import export, raycast

    rows = [
        "| mesh | vertices | export without occlusion ms | with (ray cast) ms | occluded |",
        "|---|---|---|---|---|",
    ]
    for name, mesh in ray_meshes(assets).items():
        times = {}
        hidden = 0.0
        for occ in RAY_OCCLUSIONS:
            scene = parse_scene(doc(mesh, projector(occ), 64), LIMITS)
            inputs = load_inputs(scene, LIMITS)
            runs = []
            for _ in range(3):
                # a cold job: the BVH built again (a later job of the same mesh and model
                # casts into the one the process keeps, renderer.raycast.RAY_SCENES)
                inputs.env.__dict__.pop("_ray_scene", None)
                raycast.RAY_SCENES.clear()
                start = time.perf_counter()
                coords = export.compute(list(scene.layers), inputs.env, [0.0], "f64")
                runs.append((time.perf_counter() - start) * 1e3)
            times[occ == "none"] = statistics.median(runs)
            if occ != "none":
                hidden = 1.0 - float(coords[0].valid[0].mean())
        n = len(inputs.mesh.positions)
        rows.append(f"| {name} | {n} | {times[True]:.0f} | {times[False]:.0f} | {hidden:.1%} |")
        print(rows[-1], file=sys.stderr)
    return rows


def bakes(assets: Path) -> list[str]:
    from renderer.render import render_scene

    rows = [
        "| mesh | bake | bake ms (draw, read-back, fill, file) | bake file bytes |",
        "|---|---|---|---|",
    ]
    for name, mesh in bake_meshes(assets).items():
        for size, fmt in BAKES:
            scene = parse_scene(bake_doc(mesh, size, fmt), LIMITS)
            runs = []
            for _ in range(3):
                with tempfile.TemporaryDirectory() as tmp:
                    report = render_scene(scene, Path(tmp), limits=LIMITS)
                    nbytes = (Path(tmp) / f"bake_layer0.{fmt}").stat().st_size
                runs.append(report["timings_ms"]["bake"])
            rows.append(f"| {name} | {size}² {fmt} | {statistics.median(runs):.0f} | {nbytes} |")
            print(rows[-1], file=sys.stderr)
    return rows


def unwraps(assets: Path) -> list[str]:
    from renderer.meshes import mesh_from_bytes, unwrapped

    rows = ["| mesh | triangles | vertices → after | xatlas s |", "|---|---|---|---|"]
    for name in ("spot", "stanford-bunny"):
        data = (assets / "meshes" / f"{name}.obj").read_bytes()
        mesh = mesh_from_bytes(data, "obj", "/mesh", LIMITS)
        start = time.perf_counter()
        out = unwrapped(mesh)
        s = time.perf_counter() - start
        rows.append(
            f"| {name} | {len(mesh.indices)} | {len(mesh.positions)} → {len(out.positions)} |"
            f" {s:.1f} |"
        )
        print(rows[-1], file=sys.stderr)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--assets", type=Path, default=DEFAULT_ASSETS)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", choices=["frames", "raycast", "bake", "unwrap"], default=None)
    args = ap.parse_args(argv)
    print(f"# {renderer_string(get_context())}, {np.__name__} {np.__version__}\n")
    parts = {
        "frames": lambda: frame_costs(args.assets, args.size, args.runs),
        "raycast": lambda: ray_casts(args.assets),
        "bake": lambda: bakes(args.assets),
        "unwrap": lambda: unwraps(args.assets),
    }
    for key, fn in parts.items():
        if args.only in (None, key):
            print(f"## {key}\n")
            print("\n".join(fn()))
            print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
