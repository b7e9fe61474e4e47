"""Frame coherence (DESIGN §21) against the forward path: per-frame milliseconds and the
error of ``quality.frame_coherence: auto`` against ``off``, for docs/accuracy-cost.md.

For each case the two jobs are set up side by side (one GL context); the coherent one's first
frame (its visibility pass and classify pass, then the re-shade) is timed alone, then
``--rounds`` rounds each draw + finish + read back one frame of each job in turn at the next
frame time, so a load from outside falls on both alike; then as many re-shaded frames pass by
pass (each pass finished before the next: the corner pass, the shading pass, the read-back).
Medians; the error is the PSNR of every re-shaded frame against the forward one (linear RGBA,
float), its lowest shown.

    .venv/bin/python bench/coherence.py [--size 1024] [--rounds 12] [--write]

``--write`` rewrites its section of docs/accuracy-cost.md in place (between the markers
``BEGIN`` and ``END``; appended when they are missing).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

DOC = Path(__file__).resolve().parent.parent / "docs" / "accuracy-cost.md"
BEGIN, END = "<!-- coherence: bench/coherence.py -->", "<!-- /coherence -->"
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


def scenes(assets: Path | None) -> list[tuple[str, dict[str, Any], Any]]:
    """The cases at a small size (tests/unit/test_bench_scenes.py validates each)."""
    return [(name, doc, None) for name, doc in cases(32).items()]


def frame_ms(job: Any, t: float) -> tuple[float, np.ndarray]:
    start = time.perf_counter()
    job.draw(t)
    job.finish()
    image = job.read()
    return (time.perf_counter() - start) * 1e3, image


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    rmse = float(np.sqrt(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)))
    return math.inf if rmse == 0 else -20 * math.log10(rmse)


def pass_ms(job: Any, t: float) -> dict[str, float]:
    """One re-shaded frame, pass by pass (ms): each pass's draw call finished before the
    next, so the sum is a little over the frame's."""
    co, ctx = job.coherence, job.ctx
    spent: dict[str, float] = {}
    calls = [(vao, vao.render) for vao in co.quads]

    def timed(render: Any, name: str) -> Any:
        def call(*args: Any, **kwargs: Any) -> None:
            ctx.finish()
            start = time.perf_counter()
            render(*args, **kwargs)
            ctx.finish()
            spent[name] = (time.perf_counter() - start) * 1e3

        return call

    for (vao, render), name in zip(calls, ("corners", "shading"), strict=True):
        vao.render = timed(render, name)
    try:
        job.draw(t)
        job.finish()
    finally:
        for vao, render in calls:
            vao.render = render
    start = time.perf_counter()
    job.read()
    spent["read"] = (time.perf_counter() - start) * 1e3
    return spent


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
        passes = [pass_ms(coherent, times[(k + 1) % len(times)]) for k in range(rounds)]
    finally:
        forward.release()
        coherent.release()
    off, on = statistics.median(ms[False]), statistics.median(ms[True])
    split = {k: statistics.median(p[k] for p in passes) for k in passes[0]}
    return {"off": off, "auto": on, "first": first, "psnr": worst, **split}


def section(size: int, rounds: int) -> list[str]:
    from renderer.gl.context import get_context, renderer_string

    lines = [
        BEGIN,
        "## frame_coherence (a static view re-shaded from a visibility buffer, DESIGN §21)",
        "",
        f"Measured on {renderer_string(get_context())}, {os.cpu_count()} cores,"
        f" {time.strftime('%Y-%m-%d')}, {size}² frames, median of {rounds} interleaved frames"
        " per job. Reproduce: `.venv/bin/python bench/coherence.py --size"
        f" {size} --rounds {rounds} --write` (rewrites this section in place).",
        "",
        "`frame_coherence=auto` (the default) against `off` on the same scene: **ms / frame** is"
        " draw + finish + read-back of a frame after the first (the first adds the visibility"
        " and classify passes, once per job: **first frame ms**); the error is the lowest PSNR"
        " of a re-shaded frame against the forward one (linear RGBA, float; the forward path's"
        " own error against the reference is in the tables above). The QA mask and the"
        " exported coordinates are identical (tests/render/test_coherence.py checks every"
        " effect × MSAA 0/4 × texgen stage, each at ≥ 100 dB there;"
        " tests/render/test_coherence_lod.py the same on minified trilinear textures, where the"
        " mip level decides the colour). **auto's passes** are one re-shaded frame pass by pass"
        " (each finished before the next): the corner pass (each triangle's varyings), the"
        " shading pass (each pixel's own triangles, with the layers run at its quad's other"
        " pixels for the derivatives), the read-back.",
        "",
        "| case | ms / frame off | ms / frame auto | auto / off | auto's passes ms"
        " (corners + shading + read-back) | auto's first frame ms | PSNR dB auto vs off"
        " (lowest) |",
        "|---|---|---|---|---|---|---|",
    ]
    before = os.getloadavg()[0]
    for name, doc in cases(size).items():
        r = measure(doc, rounds)
        lines.append(
            f"| {name} | {r['off']:.1f} | {r['auto']:.1f} | {r['auto'] / r['off']:.2f}"
            f" | {r['corners']:.1f} + {r['shading']:.1f} + {r['read']:.1f}"
            f" | {r['first']:.0f} | {r['psnr']:.1f} |"
        )
    after = os.getloadavg()[0]
    lines += [
        "",
        f"The machine is shared: its 1-minute load average was {before:.1f} before the run and"
        f" {after:.1f} after it ({os.cpu_count()} cores); the two jobs of a case are timed"
        " interleaved, so their ratio is steadier than their milliseconds.",
    ]
    return [*lines, "", END]


def write(lines: list[str]) -> None:
    text = DOC.read_text()
    block = "\n".join(lines)
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + block + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    DOC.write_text(text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--write", action="store_true", help="rewrite docs/accuracy-cost.md's section")
    args = ap.parse_args()
    lines = section(args.size, args.rounds)
    print("\n".join(lines))
    if args.write:
        write(lines)


if __name__ == "__main__":
    main()
