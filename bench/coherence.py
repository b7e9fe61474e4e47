"""Frame coherence (DESIGN §21) against the forward path: per-frame milliseconds and the
error of ``quality.frame_coherence: auto`` against ``off``, for docs/accuracy-cost.md.

For each case the two jobs are set up side by side (one GL context); the coherent one's first
frame (its visibility pass and classify pass, then the re-shade) is timed alone, then
``--rounds`` rounds each draw + finish + read back one frame of each job in turn at the next
frame time, so a load from outside falls on both alike. Medians; the error is the PSNR of
every re-shaded frame against the forward one (linear RGBA, float), its lowest shown.

    .venv/bin/python bench/coherence.py [--size 1024] [--rounds 12]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SCROLL = {"effect": "matrix", "texture": "grid", "scroll_per_s": [0.1, 0.0]}


def cases(size: int) -> dict[str, dict[str, Any]]:
    """The peers job's scene (bench/peers.py: 102400 triangles, a scrolling uv grid) at 4×
    MSAA and at none, and two view-dependent effects under a scrolling layer."""
    base: dict[str, Any] = {
        "mesh": {"builtin": "sphere", "subdivisions": 40},
        "camera": {"eye": [0.0, 0.6, 3.0], "target": [0, 0, 0], "fov_y_deg": 45},
        "textures": {"grid": {"builtin": "uv-grid", "size": 1024}},
        "layers": [{**SCROLL, "combine": "replace"}],
        "frames": {"count": 24, "fps": 24},
        "output": {"width": size, "height": size},
        "quality": {"msaa": 4},
    }
    sphere = [{"effect": "sphere_map", "texture": "grid", "mode": "reflection"}, SCROLL]
    projector = [
        {"effect": "projector", "texture": "grid", "eye": [1.5, 1, 2.5], "target": [0, 0, 0]},
        SCROLL,
    ]
    return {
        "peers job, msaa 4": base,
        "peers job, msaa 0": {**base, "quality": {"msaa": 0}},
        "sphere_map reflection + scroll, msaa 4": {**base, "layers": sphere},
        "projector + scroll, msaa 4, fragment texgen": {
            **base,
            "layers": projector,
            "quality": {"msaa": 4, "texgen_stage": "fragment"},
        },
    }


def frame_ms(job: Any, t: float) -> tuple[float, np.ndarray]:
    start = time.perf_counter()
    job.draw(t)
    job.finish()
    image = job.read()
    return (time.perf_counter() - start) * 1e3, image


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    rmse = float(np.sqrt(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)))
    return math.inf if rmse == 0 else -20 * math.log10(rmse)


def measure(doc: dict[str, Any], rounds: int) -> dict[str, float]:
    from renderer.gl.context import get_context
    from renderer.gl.draw import JobGL
    from renderer.gl.programs import program_cache
    from renderer.inputs import load_inputs
    from schemas import parse_scene

    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    ctx = get_context()
    programs = program_cache(ctx)
    times = scene.times()
    forward = JobGL.for_scene(ctx, programs, scene, inputs.env)
    coherent = JobGL.for_scene(ctx, programs, scene, inputs.env, coherent=True)
    try:
        assert coherent.reshading
        first, _ = frame_ms(coherent, times[0])
        ms: dict[bool, list[float]] = {False: [], True: []}
        worst = math.inf
        for k in range(rounds):
            t = times[(k + 1) % len(times)]
            images = {}
            for on, job in ((False, forward), (True, coherent)):
                spent, images[on] = frame_ms(job, t)
                ms[on].append(spent)
            worst = min(worst, psnr(images[True], images[False]))
    finally:
        forward.release()
        coherent.release()
    off, on = statistics.median(ms[False]), statistics.median(ms[True])
    return {"off": off, "auto": on, "first": first, "psnr": worst}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--rounds", type=int, default=12)
    args = ap.parse_args()
    print(f"{args.size}², median of {args.rounds} interleaved frames per job")
    print(
        "| case | ms / frame off | ms / frame auto | auto / off | auto's first frame ms"
        " | PSNR dB auto vs off (lowest) |\n|---|---|---|---|---|---|"
    )
    for name, doc in cases(args.size).items():
        r = measure(doc, args.rounds)
        print(
            f"| {name} | {r['off']:.1f} | {r['auto']:.1f} | {r['auto'] / r['off']:.2f}"
            f" | {r['first']:.0f} | {r['psnr']:.1f} |"
        )


if __name__ == "__main__":
    main()
