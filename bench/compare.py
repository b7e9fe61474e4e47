"""The cost of a render test (DESIGN §25): what ``expect`` adds to a job per compared frame
— read the new frame and the reference, compare, write diff_NNNN.png — for ``abs`` (OIIO's
compare) and ``flip`` at 256² and 1024², against the time of a 1024² job of the same scene
(tests/render/golden/combined.json, one frame, rendered and encoded). Interleaved runs;
medians.

    .venv/bin/python bench/compare.py [--runs 5]
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from renderer.compare import compare_frame, read_pair, write_diff  # noqa: E402
from renderer.encode import write_png_oiio  # noqa: E402
from renderer.render import render_scene  # noqa: E402
from schemas import parse_scene  # noqa: E402
from schemas.expect import Expect  # noqa: E402
from service.rendertests.suite import inline_files  # noqa: E402

CASE = ROOT / "tests" / "render" / "golden" / "combined.json"
SIDES = (256, 1024)
METRICS = ("abs", "flip")


def scene_at(side: int) -> dict[str, object]:
    doc = json.loads(CASE.read_text())
    doc.pop("expect")
    doc = inline_files(doc, CASE.parent)
    doc["output"] = {**copy.deepcopy(doc["output"]), "width": side, "height": side}
    doc["output"]["formats"] = ["png"]
    return doc


def compare_once(new: Path, ref: Path, metric: str, out: Path) -> tuple[float, float, float]:
    """(read both files, compare, write the diff) in ms: what the worker adds per frame."""
    expect = Expect.model_validate({"references": {"0": {"asset": "0" * 64}}, "metric": metric})
    t0 = time.perf_counter()
    a, b = read_pair(new, ref.read_bytes())  # as the worker: the frame, the upload's bytes
    t1 = time.perf_counter()
    result = compare_frame(0, a, b, expect, reference="r")
    t2 = time.perf_counter()
    write_diff(out, result.diff)
    t3 = time.perf_counter()
    return (t1 - t0) * 1e3, (t2 - t1) * 1e3, (t3 - t2) * 1e3


def main() -> None:
    from PIL import Image

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    times: dict[str, list[float]] = {"job 1024²": []}
    parts: dict[str, list[tuple[float, float, float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        frames: dict[int, tuple[Path, Path]] = {}
        for side in SIDES:
            out = Path(tmp) / f"r{side}"
            render_scene(parse_scene(scene_at(side)), out)
            new = out / "frame_0000.png"
            px = np.asarray(Image.open(new)).copy()
            px[side // 3 : side // 2, side // 3 : side // 2, :3] //= 2  # a reference that differs
            ref = Path(tmp) / f"ref{side}.png"
            write_png_oiio(ref, px, 6)  # as a frame downloaded from Texgen would be written
            frames[side] = (new, ref)
        job = parse_scene(scene_at(1024))
        for run in range(args.runs):
            t0 = time.perf_counter()
            render_scene(job, Path(tmp) / f"job{run}")
            times["job 1024²"].append((time.perf_counter() - t0) * 1e3)
            for side in SIDES:
                for metric in METRICS:
                    key = f"{metric} {side}²"
                    diff = Path(tmp) / f"diff_{key}.png".replace(" ", "_").replace("²", "")
                    got = compare_once(*frames[side], metric, diff)
                    parts.setdefault(key, []).append(got)
                    times.setdefault(key, []).append(sum(got))
    job_ms = statistics.median(times["job 1024²"])
    print(f"1024² job (combined, 1 frame): {job_ms:.0f} ms median of {args.runs}")
    print(
        "| metric | side | ms / compared frame (median, min–max) | read both + compare + write"
        " diff (medians) | ÷ the 1024² job |"
    )
    print("|---|---|---|---|---|")
    for side in SIDES:
        for metric in METRICS:
            key = f"{metric} {side}²"
            t = times[key]
            read, comp, write = (statistics.median(p[i] for p in parts[key]) for i in range(3))
            print(
                f"| {metric} | {side}² | {statistics.median(t):.1f} ({min(t):.1f}–{max(t):.1f})"
                f" | {read:.1f} + {comp:.1f} + {write:.1f} | {statistics.median(t) / job_ms:.1%} |"
            )


if __name__ == "__main__":
    main()
