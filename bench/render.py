"""Render benchmark: median ms per frame for a ~100k-triangle sphere at 1024² per effect,
MSAA 0 and 4, with read-back and encode listed apart; beside it, Mesa's fixed-function
pipeline drawing the same mesh (bench/fixed_function.py, run in its own process).

    .venv/bin/python bench/render.py [--size 1024] [--subdivisions 40] [--runs 7]
        [--anisotropy-driver]

Then the anisotropy row (DESIGN §22: no frame over 20× its anisotropy-1 frame): a 48² frame
of a rotating matrix layer (source position_object, address mirror, filter linear) at
anisotropy 4 over the same frame at anisotropy 1, with ``quality.software_anisotropy`` at its
default; ``--anisotropy-driver`` adds the driver's own filter (minutes a frame on llvmpipe).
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

from renderer import encode
from renderer.gl.context import get_context, renderer_string
from renderer.gl.draw import FrameSpec, JobGL
from renderer.gl.programs import program_cache
from renderer.inputs import load_inputs
from schemas import parse_scene
from schemas.quality import QualityKnobs

LAYERS: dict[str, dict[str, Any]] = {
    "matrix": {
        "effect": "matrix",
        "texture": "t",
        "scroll_per_s": [0.1, 0.0],
        "rotate_deg_per_s": 10,
    },
    "projector": {
        "effect": "projector",
        "texture": "t",
        "eye": [1.5, 2, 3],
        "target": [0, 0, 0],
        "fov_y_deg": 40,
        "backface": "none",
    },
    "sphere_map": {"effect": "sphere_map", "texture": "t", "mode": "reflection"},
    "environment": {"effect": "environment", "texture": "t", "mapping": "equirect"},
}


def median_ms(fn: Any, runs: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def doc(effect: str, size: int, subdivisions: int, msaa: int) -> dict[str, Any]:
    return {
        "mesh": {"builtin": "sphere", "subdivisions": subdivisions},
        "textures": {"t": {"builtin": "checker", "size": 512}},
        "layers": [LAYERS[effect]],
        "output": {"width": size, "height": size},
        "quality": {"msaa": msaa},
    }


ANISOTROPY_SIZE = 48


def aniso_doc(anisotropy: int, subdivisions: int, mode: str = "isotropic") -> dict[str, Any]:
    """The anisotropy row's scene: llvmpipe's anisotropic filter scans the whole footprint
    of a texture without mipmaps, and a 100k-triangle sphere at 48² is all sliver triangles."""
    layer = {
        "effect": "matrix",
        "texture": "t",
        "source": "position_object",
        "address": "mirror",
        "filter": "linear",
        "anisotropy": anisotropy,
        "rotate_deg_per_s": 10,
    }
    return {
        **doc("matrix", ANISOTROPY_SIZE, subdivisions, 4),
        "layers": [layer],
        "quality": {"msaa": 4, "software_anisotropy": mode},
    }


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    return [(f"{e}, msaa {m}", doc(e, 16, 2, m), None) for e in LAYERS for m in (0, 4)] + [
        (f"anisotropy {a}, {mode}", aniso_doc(a, 2, mode), None)
        for a in (1, 4)
        for mode in ("isotropic", "driver")
    ]


def frame_ms(document: dict[str, Any], runs: int) -> float:
    """Median ms of one frame (draw + finish + read-back) of a scene, its time moving."""
    scene = parse_scene(document)
    inputs = load_inputs(scene)
    ctx = get_context()
    job = JobGL.for_scene(ctx, program_cache(ctx), scene, inputs.env)
    try:
        t = [0.0]

        def frame() -> None:
            t[0] += 1 / 24
            job.draw(t[0])
            job.finish()
            job.read()

        return median_ms(frame, runs)
    finally:
        job.release()


def anisotropy_rows(subdivisions: int, runs: int, driver: bool) -> list[str]:
    rows = [
        f"| {ANISOTROPY_SIZE}² matrix layer, filter linear | ms / frame | over anisotropy 1 |",
        "|---|---|---|",
    ]
    one = frame_ms(aniso_doc(1, subdivisions), runs)
    rows.append(f"| anisotropy 1 | {one:.1f} | 1.00× |")
    cases = [("isotropic", runs)] + ([("driver", 1)] if driver else [])
    for mode, n in cases:
        ms = frame_ms(aniso_doc(4, subdivisions, mode), n)
        rows.append(f"| anisotropy 4, software_anisotropy {mode} | {ms:.1f} | {ms / one:.2f}× |")
    return rows


def ours(effect: str, size: int, subdivisions: int, msaa: int, runs: int) -> dict[str, float]:
    scene = parse_scene(doc(effect, size, subdivisions, msaa))
    inputs = load_inputs(scene)
    ctx = get_context()
    job = JobGL(
        ctx,
        program_cache(ctx),
        list(scene.layers),
        inputs.env,
        FrameSpec(size, size),
        QualityKnobs(msaa=msaa),
    )
    try:
        t = [0.0]

        def render() -> None:
            t[0] += 1 / 24
            job.draw(t[0])
            job.finish()

        result = {"render": median_ms(render, runs), "readback": median_ms(job.read, runs)}
        frame = job.read()
        with tempfile.TemporaryDirectory() as tmp:
            p = Path(tmp)
            result["png8"] = median_ms(lambda: encode.write_png(p / "a.png", frame), runs)
            result["png16"] = median_ms(lambda: encode.write_png(p / "b.png", frame, bits=16), runs)
            result["exr_half"] = median_ms(lambda: encode.write_exr(p / "c.exr", frame), runs)
        result["triangles"] = float(len(inputs.mesh.indices))
        return result
    finally:
        job.release()


def fixed_function(size: int, subdivisions: int, msaa: int, runs: int) -> dict[str, float]:
    script = Path(__file__).with_name("fixed_function.py")
    try:
        out = subprocess.run(
            [sys.executable, str(script), str(size), str(subdivisions), str(msaa), str(runs)],
            capture_output=True,
            text=True,
            timeout=600,
        )
    except subprocess.TimeoutExpired:
        return {}
    if out.returncode != 0:
        print(f"fixed-function peer failed: {out.stderr.strip()[-400:]}", file=sys.stderr)
        return {}
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--subdivisions", type=int, default=40)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--anisotropy-driver", action="store_true")
    ap.add_argument("--only-anisotropy", action="store_true")
    args = ap.parse_args()
    print(f"GL: {renderer_string(get_context())}")
    if args.only_anisotropy:
        print("\n".join(anisotropy_rows(args.subdivisions, args.runs, args.anisotropy_driver)))
        return
    print(f"{args.size}², sphere subdivisions {args.subdivisions}, median of {args.runs} runs (ms)")
    print()
    print(
        "| effect | MSAA | texgen render | fixed-function render | ratio | read-back "
        "| PNG 8 | PNG 16 | EXR half |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for msaa in (0, 4):
        peer = fixed_function(args.size, args.subdivisions, msaa, args.runs)
        for effect in LAYERS:
            r = ours(effect, args.size, args.subdivisions, msaa, args.runs)
            ff = peer.get(effect)
            ratio = f"{r['render'] / ff:.2f}×" if ff else "n/a"
            ff_s = f"{ff:.1f}" if ff else "n/a"
            print(
                f"| {effect} | {msaa} | {r['render']:.1f} | {ff_s} | {ratio} | "
                f"{r['readback']:.1f} | {r['png8']:.1f} | {r['png16']:.1f} | "
                f"{r['exr_half']:.1f} |",
                flush=True,
            )
    print(f"\ntriangles: {int(r['triangles'])}\n")
    print("\n".join(anisotropy_rows(args.subdivisions, args.runs, args.anisotropy_driver)))


if __name__ == "__main__":
    main()
