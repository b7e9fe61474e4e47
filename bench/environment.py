"""What each environment parameterisation costs (DESIGN §12): for the equirect, cube and
dual-paraboloid mappings and the sphere map (per vertex and per fragment) at equal texel
budgets, the error of a rendered frame against a float64 reference that looks each pixel's
reflected direction up in the source panorama at its full resolution, the GL ms per frame,
the float64 conversion's ms, and each map's texel solid-angle spread (max / min, computed
numerically); then the sphere map's view dependence: made for one camera, seen from two
others, beside the view-independent mappings from the same cameras. Writes
docs/environment-maps.md and docs/environment-maps.png.

    .venv/bin/python bench/environment.py [--size 384] [--budgets 0.25,1,4] [--runs 5]
"""

from __future__ import annotations

import argparse
import base64
import datetime as dt
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from renderer import envmaps
from renderer import transforms as tf
from renderer.gl.context import get_context, renderer_string
from renderer.gl.draw import JobGL
from renderer.gl.programs import program_cache
from renderer.inputs import load_inputs
from renderer.meshes import load_mesh
from renderer.reference import psnr, render_reference
from schemas import DEFAULT_LIMITS, parse_scene
from schemas.texture import layout_shape

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_ASSETS = ROOT.parent / "shared" / "assets"
MAPPINGS = ("equirect", "cube", "dual_paraboloid")
CAMERAS = {  # A: the sphere map's own (its eye space is world space); B, C: others
    "A": [0.0, 0.0, 3.2],
    "B (45°)": [3.2 * math.sin(math.pi / 4), 0.8, 3.2 * math.cos(math.pi / 4)],
    "C (90°)": [-3.2, 1.2, 0.0],
}


def b64(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode()


def size_for(layout: str, mtexel: float) -> int:
    return max(2, round(math.sqrt(mtexel * 1e6 / math.prod(layout_shape(layout, 1)))))


def fit(mesh: dict[str, Any]) -> list[list[float]]:
    """A model matrix that centres the mesh and scales it to 2 across."""
    m = load_mesh(parse_scene({"mesh": mesh}).mesh, DEFAULT_LIMITS)
    lo, hi = m.positions.min(axis=0), m.positions.max(axis=0)
    s = 2.0 / float(np.max(hi - lo))
    model = tf.trs([0, 0, 0], [15, 30, 0], [1, 1, 1]) @ tf.scale([s, s, s])
    rows: list[list[float]] = (model @ tf.translate(-(lo + hi) / 2)).tolist()
    return rows


def scene(
    mesh: dict[str, Any],
    model: list[list[float]],
    pano: dict[str, Any],
    eye: list[float],
    layer: dict[str, Any],
    texture: dict[str, Any] | None,
    size: int,
    stage: str = "fragment",
) -> dict[str, Any]:
    textures: dict[str, Any] = {"pano": pano}
    if texture is not None:
        textures["map"] = texture
    return {
        "mesh": mesh,
        "model": model,
        "camera": {"eye": eye, "target": [0, 0, 0], "fov_y_deg": 40},
        "textures": textures,
        "layers": [{"filter": "linear", "combine": "replace", **layer}],
        "output": {"width": size, "height": size, "formats": ["exr"], "texcoords": "none"},
        "quality": {"msaa": 0, "texgen_stage": stage, "filter": "layer"},
    }


TRUTH = {"effect": "environment", "texture": "pano", "mapping": "equirect"}


def map_cases(
    pano: dict[str, Any], mtexel: float
) -> list[tuple[str, dict[str, Any], dict[str, Any], str]]:
    """(name, layer, its texture, texgen stage) of every parameterisation at ``mtexel``."""
    cases: list[tuple[str, dict[str, Any], dict[str, Any], str]] = []
    for mapping in MAPPINGS:
        n = size_for(mapping, mtexel)
        tex = {"convert": "pano", "from": "equirect", "to": mapping, "size": n}
        layer = {"effect": "environment", "texture": "map", "mapping": mapping}
        cases.append((mapping, layer, tex, "fragment"))
    sm = {"sphere_map_from": pano, "size": size_for("sphere", mtexel)}
    for stage in ("vertex", "fragment"):
        layer = {"effect": "sphere_map", "texture": "map", "mode": "reflection"}
        cases.append((f"sphere map, per {stage}", layer, sm, stage))
    return cases


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    mesh = {"data": b64(assets / "meshes" / "teapot.obj"), "format": "obj"}
    pano = {"data": b64(assets / "textures" / "pisa.jpg")}
    model = fit(mesh)
    eye = CAMERAS["A"]
    out = [("truth", scene(mesh, model, pano, eye, TRUTH, None, 16), None)]
    for name, layer, tex, stage in map_cases(pano, 0.01):
        out.append((name, scene(mesh, model, pano, eye, layer, tex, 16, stage), None))
    return out


def frame(doc: dict[str, Any], runs: int) -> tuple[np.ndarray, float, float]:
    """(linear RGBA frame, median GL ms per frame, ms to load the inputs: the conversion)."""
    parsed = parse_scene(doc)
    start = time.perf_counter()
    inputs = load_inputs(parsed)
    load_ms = (time.perf_counter() - start) * 1e3
    ctx = get_context()
    job = JobGL.for_scene(ctx, program_cache(ctx), parsed, inputs.env)
    try:
        times = []
        for k in range(runs + 1):
            start = time.perf_counter()
            job.draw(0.0)
            job.finish()
            if k:
                times.append((time.perf_counter() - start) * 1e3)
        return job.read().copy(), statistics.median(times), load_ms
    finally:
        job.release()


def interior(coverage: np.ndarray) -> np.ndarray:
    keep = coverage > 0.99
    k = keep.copy()
    k[1:] &= keep[:-1]
    k[:-1] &= keep[1:]
    k[:, 1:] &= keep[:, :-1]
    k[:, :-1] &= keep[:, 1:]
    return k


def error_db(got: np.ndarray, ref: Any) -> float:
    cov = interior(ref.coverage)
    rmse = float(np.sqrt(((got[..., :3] - ref.image[..., :3])[cov] ** 2).mean()))
    return psnr(rmse)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--assets", type=Path, default=Path(os.environ.get("TEXGEN_ASSETS", DEFAULT_ASSETS))
    )
    ap.add_argument("--size", type=int, default=384, help="frame side")
    ap.add_argument("--budgets", default="0.25,1,4", help="Mtexel per map")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--meshes", default="teapot,stanford-bunny")
    ap.add_argument("--panoramas", default="pisa.jpg,field.jpg")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "environment-maps.md")
    args = ap.parse_args(argv)
    budgets = [float(b) for b in args.budgets.split(",")]
    a = args.assets
    meshes = {
        n: {"data": b64(a / "meshes" / f"{n}.obj"), "format": "obj"} for n in args.meshes.split(",")
    }
    panos = {p: {"data": b64(a / "textures" / p)} for p in args.panoramas.split(",")}
    print(f"GL: {renderer_string(get_context())}", flush=True)

    rows: list[dict[str, Any]] = []  # camera A, every mapping and budget
    views: list[dict[str, Any]] = []  # every camera at the middle budget
    middle = budgets[len(budgets) // 2]
    for mesh_name, mesh in meshes.items():
        model = fit(mesh)
        for pano_name, pano in panos.items():
            refs = {}
            for cam, eye in CAMERAS.items():
                doc = scene(mesh, model, pano, eye, TRUTH, None, args.size)
                parsed = parse_scene(doc)
                refs[cam] = render_reference(parsed, load_inputs(parsed).env, 0.0, samples=1)
            for mtexel in budgets:
                for name, layer, tex, stage in map_cases(pano, mtexel):
                    cams = CAMERAS if mtexel == middle else {"A": CAMERAS["A"]}
                    for cam, eye in cams.items():
                        doc = scene(mesh, model, pano, eye, layer, tex, args.size, stage)
                        got, ms, load_ms = frame(doc, args.runs)
                        db = error_db(got, refs[cam])
                        rec = {
                            "mesh": mesh_name, "pano": pano_name, "mapping": name,
                            "mtexel": mtexel, "camera": cam, "psnr": db, "ms": ms,
                            "convert_ms": load_ms,
                        }  # fmt: skip
                        if cam == "A":
                            rows.append(rec)
                        if mtexel == middle:
                            views.append(rec)
                        print(
                            f"{mesh_name:15s} {pano_name:10s} {name:24s} {mtexel:5.2f} Mtexel"
                            f" camera {cam:8s} {db:6.2f} dB {ms:7.2f} ms",
                            flush=True,
                        )
    spread = {
        (layout, mt): envmaps.solid_angle_spread(layout, size_for(layout, mt))
        for layout in (*MAPPINGS, "sphere")
        for mt in budgets
    }
    write_report(args, budgets, rows, views, spread)
    return 0


def mean(values: list[float]) -> float:
    return sum(values) / len(values)


def write_report(
    args: argparse.Namespace,
    budgets: list[float],
    rows: list[dict[str, Any]],
    views: list[dict[str, Any]],
    spread: dict[tuple[str, float], float],
) -> None:
    names = list(dict.fromkeys(r["mapping"] for r in rows))
    layout_of = {n: ("sphere" if n.startswith("sphere") else n) for n in names}
    lines = [
        "# Environment maps: what each parameterisation costs",
        "",
        f"Generated by `.venv/bin/python bench/environment.py --size {args.size} --budgets"
        f" {args.budgets} --runs {args.runs}` on {dt.date.today().isoformat()}"
        f" ({renderer_string(get_context())}, {os.cpu_count()} cores; the machine may have been"
        " shared, so the times are indicative, the PSNR figures exact);"
        f" {args.size}² frames, one sample per pixel,"
        " bilinear filtering (no mipmaps: the error is the parameterisation's, not the"
        f" filter's), median GL time of {args.runs} draws. Meshes: {args.meshes}; panoramas:"
        f" {args.panoramas} (1024 × 512 equirect, ../shared/assets).",
        "",
        "The reference is float64: per pixel, the reflected view direction in world space on"
        " the surface the pixel sees (``renderer/reference.py``), looked up bilinearly in the"
        " source panorama at its full resolution. Each map is made from the panorama by"
        " ``envmaps.convert`` (float64, area-averaged where it shrinks), at the size that"
        " spends the budget: equirect and dual paraboloid 2N × N, cube 6 × N², sphere N²."
        " Maps above the panorama's 0.5 Mtexel are upsampled from it: the error left there"
        " is the second resampling's, which shrinks as the map's texels do. PSNR over pixels"
        " one or more inside the silhouette, averaged over meshes and panoramas; ms is the"
        " mean of the meshes' frames (the bunny's 69k triangles cost about 5× the teapot's"
        " 6k; per mesh in the last table). The solid-angle spread is max / min texel solid"
        " angle over the texels a lookup reaches (a sphere map's wholly inside its disc).",
        "",
        "## Error and time against the texel budget (camera A)",
        "",
        "| mapping | "
        + " | ".join(f"{b:g} Mtexel: PSNR dB / ms" for b in budgets)
        + " | solid-angle spread (max/min) at "
        + ", ".join(f"{b:g}" for b in budgets)
        + " |",
        "|---|" + "---|" * (len(budgets) + 1),
    ]
    for n in names:
        cells = []
        for b in budgets:
            sel = [r for r in rows if r["mapping"] == n and r["mtexel"] == b]
            cells.append(
                f"{mean([r['psnr'] for r in sel]):.2f} / {mean([r['ms'] for r in sel]):.2f}"
            )
        sp = ", ".join(f"{spread[(layout_of[n], b)]:.1f}" for b in budgets)
        lines.append(f"| {n} | " + " | ".join(cells) + f" | {sp} |")
    for b in budgets:
        db = {
            n: mean([r["psnr"] for r in rows if r["mapping"] == n and r["mtexel"] == b])
            for n in names
        }
        best = max(db, key=lambda n: db[n])
        others = ", ".join(f"{n} {db[n] - db[best]:+.2f}" for n in names if n != best)
        lines.append(
            f"\nAt {b:g} Mtexel the least error is {best}'s ({db[best]:.2f} dB; {others} dB)."
        )
    lines += [
        "",
        "Conversion from the panorama, ms (float64, once per texture; cached by the worker):",
        "",
        "| mapping | " + " | ".join(f"{b:g} Mtexel" for b in budgets) + " |",
        "|---|" + "---|" * len(budgets),
    ]
    for n in names:
        if n.endswith("per fragment"):
            continue
        cells = []
        for b in budgets:
            sel = [r for r in rows if r["mapping"] == n and r["mtexel"] == b]
            cells.append(f"{max(r['convert_ms'] for r in sel):.0f}")
        lines.append(f"| {n.replace(', per vertex', '')} | " + " | ".join(cells) + " |")
    mid = budgets[len(budgets) // 2]
    lines += [
        "",
        f"## View dependence ({mid:g} Mtexel)",
        "",
        "The sphere map is made for camera A (its eye space is world space there) and seen"
        " from B and C; the other mappings are in world space and do not care. PSNR dB:",
        "",
        "| mapping | " + " | ".join(f"camera {c}" for c in CAMERAS) + " |",
        "|---|" + "---|" * len(CAMERAS),
    ]
    for n in names:
        cells = [
            f"{mean([v['psnr'] for v in views if v['mapping'] == n and v['camera'] == c]):.2f}"
            for c in CAMERAS
        ]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines += ["", "Per mesh and panorama (camera A):", ""]
    lines += ["| mesh | panorama | mapping | Mtexel | PSNR dB | ms |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['mesh']} | {r['pano']} | {r['mapping']} | {r['mtexel']:g} | {r['psnr']:.2f}"
            f" | {r['ms']:.2f} |"
        )
    plotted = write_plot(args.out.with_suffix(".png"), budgets, rows, views, names)
    lines += ["", "![PSNR against the texel budget](environment-maps.png)" if plotted else ""]
    args.out.write_text("\n".join(lines).rstrip() + "\n")
    print(f"wrote {args.out}")


def write_plot(
    path: Path,
    budgets: list[float],
    rows: list[dict[str, Any]],
    views: list[dict[str, Any]],
    names: list[str],
) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    for n in names:
        ys = [
            mean([r["psnr"] for r in rows if r["mapping"] == n and r["mtexel"] == b])
            for b in budgets
        ]
        left.plot(budgets, ys, marker="o", label=n)
    left.set_xscale("log")
    left.set_xticks(budgets, [f"{b:g}" for b in budgets])
    left.minorticks_off()
    left.set_xlabel("texel budget (Mtexel)")
    left.set_ylabel("PSNR against the float64 reference (dB)")
    left.set_title("camera A")
    left.legend(fontsize=8)
    cams = list(CAMERAS)
    width = 0.8 / len(names)
    for k, n in enumerate(names):
        ys = [
            mean([v["psnr"] for v in views if v["mapping"] == n and v["camera"] == c]) for c in cams
        ]
        right.bar([i + k * width for i in range(len(cams))], ys, width, label=n)
    right.set_xticks([i + 0.4 - width / 2 for i in range(len(cams))], cams)
    right.set_ylabel("PSNR (dB)")
    right.set_title("one map, three cameras")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


if __name__ == "__main__":
    sys.exit(main())
