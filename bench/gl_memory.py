"""The GL worker's peak resident memory against its framebuffer's samples (DESIGN §28: a
valid scene fits the GL) — what ``service.jobs.fit``'s budget rule is measured from.

Each case renders in a fresh interpreter (a GL context of its own) a textured cube, two
frames of a scrolling layer (the frame-coherent path: a visibility buffer per sample too),
PNG out and no coordinates, and reports the peak RSS (``ru_maxrss``) over an idle context's:

    python bench/gl_memory.py            # the table
    python bench/gl_memory.py --quick    # two small cases
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from typing import Any

CASES = [(512, 1, 0), (512, 2, 4), (1024, 1, 4), (1024, 2, 0), (1024, 2, 4), (2048, 1, 4)]
QUICK = CASES[:2]

CHILD = """
import json, resource, sys, tempfile
from pathlib import Path
from renderer.gl.context import get_context
get_context()
import renderer.render
from renderer.render import render_scene
from schemas import parse_scene
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
scene = parse_scene(json.loads(sys.argv[1]))
with tempfile.TemporaryDirectory() as out:
    report = render_scene(scene, Path(out))
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"base": base, "peak": peak, "samples_used": report.get("msaa_samples")}))
"""


def doc(side: int, ss: int, msaa: int) -> dict[str, Any]:
    """The measured scene: a textured cube, two frames of a scrolling layer, PNG out."""
    return {
        "mesh": {"builtin": "cube"},
        "textures": {"grid": {"builtin": "uv-grid", "size": 256}},
        "layers": [{"effect": "matrix", "texture": "grid", "scroll_per_s": [0.25, 0]}],
        "frames": {"times": [0.0, 0.5]},
        "quality": {"supersample": ss, "msaa": msaa},
        "output": {"width": side, "height": side, "formats": ["png"], "texcoords": "none"},
    }


def scenes(assets: Any) -> list[tuple[str, dict[str, Any], None]]:
    """Every case's scene at 32² (tests/unit/test_bench_scenes.py validates them)."""
    return [(f"{side}² ss {ss} msaa {msaa}", doc(32, ss, msaa), None) for side, ss, msaa in CASES]


def measure(side: int, ss: int, msaa: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory():
        out = subprocess.run(
            [sys.executable, "-c", CHILD, json.dumps(doc(side, ss, msaa))],
            capture_output=True,
            text=True,
            check=True,
        )
    got: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return got


def main() -> None:
    cases = QUICK if "--quick" in sys.argv else CASES
    print("| output | supersample | msaa | samples (M) | peak − idle RSS (MB) | B / sample |")
    print("|---|---|---|---|---|---|")
    for side, ss, msaa in cases:
        m = measure(side, ss, msaa)
        samples = (side * ss) ** 2 * max(1, msaa)
        extra = m["peak"] - m["base"]
        print(
            f"| {side}² | {ss} | {msaa} | {samples / 1e6:.1f} | {extra / 2**20:.0f} |"
            f" {extra / samples:.1f} |"
        )


if __name__ == "__main__":
    main()
