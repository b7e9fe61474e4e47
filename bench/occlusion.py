"""Projector occlusion's accuracy against its cost (DESIGN §13, issue 12): each depth-pass
knob (resolution, bias, slope bias, filter) against a float64 reference that decides every
pixel's visibility from the projector by ray casting; writes its section of
docs/accuracy-cost.md in place (``bench/accuracy.py`` includes the same section when it
rewrites the file).

    .venv/bin/python bench/occlusion.py [--size 256] [--runs 7] [--assets DIR]

Per pixel the scene's layer is a white texture over a black border (replace, no back-face
fix), so a frame's red channel is the fraction of the depth map's taps that say lit, and the
reference's is 1 exactly where the segment to the projector's eye is clear. On the pixels the
mesh covers inside the frustum: **acne** = lit by the reference, shadowed by the depth pass
(lit < 0.5); **leaks** = the other way (peter-panning, light through thin parts).
"""

from __future__ import annotations

import argparse
import base64
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from testing import meshes

DEFAULT_ASSETS = Path(__file__).resolve().parent.parent.parent / "shared" / "assets"
BEGIN, END = "<!-- occlusion: bench/occlusion.py -->", "<!-- /occlusion -->"

BASE = {"mode": "depth", "resolution": 2048, "bias": 0.0001, "slope_bias": 2.0, "filter": "pcf3"}
KNOBS: list[tuple[str, dict[str, Any] | None]] = [
    ("default (2048², bias 0.0001, pcf3)", {}),
    ("resolution=256", {"resolution": 256}),
    ("resolution=512", {"resolution": 512}),
    ("resolution=1024", {"resolution": 1024}),
    ("resolution=4096", {"resolution": 4096}),
    ("bias=0", {"bias": 0.0}),
    ("bias=0.00005", {"bias": 0.00005}),
    ("bias=0.0005", {"bias": 0.0005}),
    ("bias=0.002", {"bias": 0.002}),
    ("bias=0.01", {"bias": 0.01}),
    ("slope_bias=0", {"slope_bias": 0.0}),
    ("slope_bias=8", {"slope_bias": 8.0}),
    ("bias=0, slope_bias=0", {"bias": 0.0, "slope_bias": 0.0}),
    ("filter=nearest", {"filter": "nearest"}),
    ("filter=pcf5", {"filter": "pcf5"}),
    ("occlusion none", None),
]


def white_png() -> str:
    import OpenImageIO as oiio

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "white.png"
        out = oiio.ImageOutput.create(str(path))
        out.open(str(path), oiio.ImageSpec(4, 4, 4, oiio.UINT8))
        out.write_image(np.full((4, 4, 4), 255, dtype=np.uint8))
        out.close()
        return base64.b64encode(path.read_bytes()).decode()


def cases(assets: Path, size: int) -> list[tuple[str, dict[str, Any]]]:
    white = {"data": white_png()}
    layer = {
        "effect": "projector", "texture": "w", "target": [0, 0, 0], "fov_y_deg": 40,
        "backface": "none", "combine": "replace", "filter": "nearest",
        "border_color": [0, 0, 0, 1],
    }  # fmt: skip
    out = {"width": size, "height": size, "formats": ["exr"], "texcoords": "none"}
    quality = {"msaa": 0, "texgen_stage": "fragment"}
    bunny = base64.b64encode((assets / "meshes" / "stanford-bunny.obj").read_bytes()).decode()
    sphere_plane = meshes.sphere_over_plane((0.0, 0.7, 0.0), 0.5)
    return [
        (
            "bunny, self-occlusion (the ear on the body, the body on itself)",
            {
                "mesh": {"data": bunny, "format": "obj"},
                "model": {"scale": [11, 11, 11], "translate": [0.2, -1.1, 0]},
                "camera": {"eye": [0.0, 0.4, 2.6], "target": [0, 0, 0], "fov_y_deg": 40},
                "textures": {"w": white},
                "layers": [{**layer, "eye": [1.2, 1.6, 1.8], "fov_y_deg": 45}],
                "output": out,
                "quality": quality,
            },
        ),
        (
            "sphere over a plane, projector 20° above the horizon (grazing, long shadow)",
            {
                "mesh": sphere_plane,
                "camera": {"eye": [0.0, 3.5, 3.5], "target": [0, 0, 0], "fov_y_deg": 50},
                "textures": {"w": white},
                "layers": [{**layer, "eye": [-5.0, 1.82, 0.0], "fov_y_deg": 40}],
                "output": out,
                "quality": quality,
            },
        ),
    ]


def with_occlusion(doc: dict[str, Any], occlusion: Any) -> dict[str, Any]:
    """The case's scene with its projector's ``occlusion`` set."""
    return {**doc, "layers": [{**doc["layers"][0], "occlusion": occlusion}]}


def knob_occlusion(knob: dict[str, Any] | None) -> Any:
    return "none" if knob is None else {**BASE, **knob}


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``measure`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    out = []
    for name, doc in cases(assets, 16):
        out.append((f"{name}, reference", with_occlusion(doc, {"mode": "depth"}), None))
        out += [(f"{name}, {label}", with_occlusion(doc, knob_occlusion(knob)), None)
                for label, knob in KNOBS]  # fmt: skip
    return out


def job_costs(scene: Any, env: Any, runs: int, repeats: int = 3) -> tuple[float, float, Any]:
    """(ms per frame: the median over ``repeats`` fresh jobs of ``time_frames``'s median of
    ``runs`` frames; ms to set a job up, its depth passes included, median; the last frame).
    Each job draws its depth maps anew: the context's kept maps are dropped before it (a
    worker's later job of the same projector would reuse them, ``renderer.gl.depth``)."""
    from bench.accuracy_cases import time_frames
    from renderer.gl.context import get_context
    from renderer.gl.depth import depth_maps
    from renderer.gl.draw import JobGL
    from renderer.gl.programs import program_cache

    ctx = get_context()
    programs = program_cache(ctx)
    setups, frames = [], []
    for _ in range(repeats):
        depth_maps(ctx).release()
        start = time.perf_counter()
        job = JobGL.for_scene(ctx, programs, scene, env)
        job.finish()
        setups.append((time.perf_counter() - start) * 1e3)
        try:
            frames.append(time_frames(job, 0.0, runs))
            frame = job.read()
        finally:
            job.release()
    return statistics.median(frames), statistics.median(setups), frame


def measure(doc: dict[str, Any], runs: int, log: Any) -> tuple[list[list[str]], float]:
    from renderer.inputs import load_inputs
    from renderer.reference import render_reference
    from schemas import parse_scene

    scene = parse_scene(with_occlusion(doc, {"mode": "depth"}))
    inputs = load_inputs(scene)
    start = time.perf_counter()
    ref = render_reference(scene, inputs.env, 0.0, samples=1)
    ref_ms = (time.perf_counter() - start) * 1e3
    # the frustum's footprint: lit with occlusion off (the reference without it)
    open_scene = parse_scene(with_occlusion(doc, "none"))
    frustum = render_reference(open_scene, inputs.env, 0.0, samples=1).image[..., 0] > 0.5
    pixels = (ref.coverage > 0.99) & frustum
    ref_lit = ref.image[..., 0] > 0.5
    rows = []
    for label, knob in KNOBS:
        s = parse_scene(with_occlusion(doc, knob_occlusion(knob)))
        ms, setup, frame = job_costs(s, inputs.env, runs)
        lit = frame[..., 0] >= 0.5
        acne = float((pixels & ref_lit & ~lit).sum() / pixels.sum() * 100)
        leak = float((pixels & ~ref_lit & lit).sum() / pixels.sum() * 100)
        rows.append([label, f"{acne:.2f}%", f"{leak:.2f}%", f"{ms:.2f}", f"{setup:.1f}"])
        log(
            f"  {label:24s} acne {acne:6.2f}%  leaks {leak:6.2f}%  {ms:7.2f} ms  set-up {setup:.1f}"
        )
    return rows, ref_ms


def section(assets: Path, size: int, runs: int, log: Any = lambda _: None) -> list[str]:
    """The markdown section, between its markers."""
    from renderer.gl.context import get_context, renderer_string

    gl = renderer_string(get_context())
    out = [
        BEGIN,
        "## Projector occlusion (the depth pass)",
        "",
        f"Measured on {gl}, {os.cpu_count()} cores, {size}² frames, median of {runs} × 3 frames"
        f" per knob. Reproduce: `.venv/bin/python bench/occlusion.py --size {size} --runs"
        f" {runs}` (rewrites this section in place).",
        "",
        "Each row changes one knob of `occlusion` from its defaults (`resolution` 2048, `bias`"
        " 0.0001 depth units, `slope_bias` 2 (glPolygonOffset's factor), `filter` pcf3)."
        " The reference decides each pixel's visibility from the projector in float64 by ray"
        " casting (embree), the export's rule (DESIGN §13: blocked farther than ε = 1e-6 ×"
        " the bounding box's diagonal). The layer is a white texture over a black border,"
        " replace, without the back-face fix, so the frame's red channel is the fraction of"
        " depth-map taps that say lit. On the covered pixels inside the frustum:",
        "",
        "- **acne**: lit by the reference, shadowed by the depth pass (self-shadowing:"
        " too little bias, too coarse a map);",
        "- **leaks**: shadowed by the reference, lit by the depth pass (peter-panning from"
        " too much bias; light through parts thinner than a depth texel);",
        "- **ms / frame**: draw + finish + read-back (the lookup and its taps);"
        " **set-up ms**: the job's GL set-up, the depth pass included (once per job: a"
        " projector does not move between frames).",
        "",
        "PCF changes how soft a shadow's edge looks (the colour mixes by the lit fraction),"
        " not which side of one half a pixel falls on: its acne and leaks are nearest's, at"
        " 1.2× (pcf3) and 1.6× (pcf5) nearest's frame time at 1024² (bench/projectors.py). The"
        " constant bias trades acne for leaks; at a"
        " grazing angle the slope bias is what keeps acne away (tests/stability: a projector"
        " 2° above a plane has 10% acne with the default constant bias alone, none with the"
        " slope bias).",
        "",
    ]
    for name, doc in cases(assets, size):
        log(name)
        rows, ref_ms = measure(doc, runs, log)
        out += [
            f"### {name}",
            "",
            f"Reference (ray cast per pixel): {ref_ms:.0f} ms.",
            "",
            "| knob | acne | leaks | ms / frame | set-up ms |",
            "|---|---|---|---|---|",
            *[f"| {' | '.join(r)} |" for r in rows],
            "",
        ]
    return [*out, END]


def replace_section(path: Path, lines: list[str]) -> None:
    text = path.read_text() if path.exists() else ""
    block = "\n".join(lines)
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        text = head + block + tail
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    path.write_text(text)


def figure(assets: Path, path: Path, size: int = 320) -> None:
    """docs/projector-occlusion.png: the bunny under a projector without occlusion (the
    image shines through the ear onto the body and through the body), with the depth pass,
    and that layer baked into the bunny's generated uvs."""
    from renderer import encode
    from renderer.render import render_scene
    from schemas import parse_scene

    bunny = base64.b64encode((assets / "meshes" / "stanford-bunny.obj").read_bytes()).decode()
    layer = {
        "effect": "projector", "texture": "g", "eye": [1.4, 1.2, 1.6], "target": [0, 0, 0],
        "fov_y_deg": 40, "backface": "none", "combine": "replace",
        "border_color": [0.12, 0.12, 0.12, 1],
    }  # fmt: skip
    doc: dict[str, Any] = {
        "mesh": {"data": bunny, "format": "obj", "uvs": "generate"},
        "model": {"scale": [11, 11, 11], "translate": [0.2, -1.1, 0]},
        "camera": {"eye": [-1.2, 0.6, 2.4], "target": [0, 0, 0], "fov_y_deg": 40},
        "textures": {"g": {"builtin": "uv-grid", "size": 512}},
        "base_color": [0.12, 0.12, 0.12, 1],
        "background": [1, 1, 1, 1],
        "layers": [layer],
        "output": {"width": size, "height": size, "formats": ["exr"], "texcoords": "none",
                   "background": [1, 1, 1, 1]},
        "quality": "balanced",
    }  # fmt: skip
    doc.pop("background")
    panels = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, occ in enumerate(["none", {"mode": "depth"}]):
            d = {**doc, "layers": [{**layer, "occlusion": occ}]}
            if k == 1:
                bake = [{"layer": 0, "size": 3 * size, "format": "exr"}]
                d["output"] = {**d["output"], "bake": bake}
            render_scene(parse_scene(d), Path(tmp) / str(k))
            panels.append(encode.read_image(Path(tmp) / str(k) / "frame_0000.exr"))
        big = encode.read_image(Path(tmp) / "1" / "bake_layer0.exr")
    bake = big.reshape(size, 3, size, 3, 4).mean(axis=(1, 3))  # 3 × 3 texels a pixel
    white = np.ones_like(bake)
    bake = bake + white * (1.0 - bake[..., 3:4])  # over white, where the layer does not apply
    gap = np.ones((size, 8, 4), dtype=np.float32)
    strip = np.concatenate([panels[0], gap, panels[1], gap, bake], axis=1)
    encode.write_png(path, np.ascontiguousarray(strip, dtype=np.float32))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--assets", type=Path, default=DEFAULT_ASSETS)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--doc", type=Path, default=Path("docs/accuracy-cost.md"))
    ap.add_argument(
        "--figure", type=Path, help="write only the figure (docs/projector-occlusion.png)"
    )
    args = ap.parse_args(argv)
    if not args.assets.is_dir():
        print(f"error: no assets at {args.assets} (--assets DIR)", file=sys.stderr)
        return 2
    if args.figure:
        figure(args.assets, args.figure)
        print(f"wrote {args.figure}", file=sys.stderr)
        return 0
    lines = section(args.assets, args.size, args.runs, lambda s: print(s, file=sys.stderr))
    replace_section(args.doc, lines)
    print(f"wrote {args.doc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
