"""Frame read-back (issue 13, DESIGN §17): ``glReadPixels`` straight into client memory, as
``renderer/gl/targets.py`` does, against reading through two pixel buffer objects so that
frame k+1 draws while frame k is read. A 1024² RGBA32F target (what the frame pipeline reads),
a full-screen draw per frame, the pixels copied into numpy either way; medians of alternating
runs.

    .venv/bin/python bench/readback.py [--runs 5] [--frames 40] [--size 1024]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

VERT = "#version 330\nin vec2 p;\nvoid main() { gl_Position = vec4(p, 0.0, 1.0); }\n"
FRAG = """#version 330
out vec4 c;
uniform float t;
void main() { c = vec4(sin(gl_FragCoord.x * 0.01 + t), cos(gl_FragCoord.y * 0.01), 0.5, 1.0); }
"""


def main() -> None:
    from renderer.gl.context import get_context, renderer_string

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--size", type=int, default=1024)
    args = ap.parse_args()
    ctx = get_context()
    n, w = args.frames, args.size
    fbo = ctx.framebuffer(color_attachments=[ctx.texture((w, w), 4, dtype="f4")])
    prog = ctx.program(vertex_shader=VERT, fragment_shader=FRAG)
    vbo = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], dtype="f4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "2f", "p")])
    pbos = [ctx.buffer(reserve=w * w * 16) for _ in range(2)]
    frames: list[np.ndarray] = []

    def draw(k: int) -> None:
        fbo.use()
        prog["t"].value = float(k)
        vao.render()

    def direct() -> None:
        for k in range(n):
            draw(k)
            ctx.finish()
            frames.append(np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4"))

    def buffered() -> None:
        for k in range(n):
            draw(k)
            fbo.read_into(pbos[k % 2], components=4, dtype="f4")
            if k:
                frames.append(np.frombuffer(pbos[(k - 1) % 2].read(), dtype="f4"))
        frames.append(np.frombuffer(pbos[(n - 1) % 2].read(), dtype="f4"))

    times: dict[str, list[float]] = {"direct": [], "two PBOs": []}
    direct()  # warm up
    frames.clear()
    for _ in range(args.runs):
        for name, run in (("direct", direct), ("two PBOs", buffered)):
            t0 = time.perf_counter()
            run()
            times[name].append((time.perf_counter() - t0) / n * 1e3)
            frames.clear()
    print(f"{w}² RGBA32F, {n} frames a run, median of {args.runs} alternating runs,")
    print(f"on {renderer_string(ctx)}:")
    print("| read-back | ms per frame (draw + read) |\n|---|---|")
    for name, ms in times.items():
        print(f"| {name} | {statistics.median(ms):.1f} |")


if __name__ == "__main__":
    main()
