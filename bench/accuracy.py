"""Accuracy against its cost (DESIGN §7): measure every knob on the real assets and write
docs/accuracy-cost.md and docs/accuracy-cost.png (``texgen bench accuracy`` runs this file).

    .venv/bin/python bench/accuracy.py [--size 256] [--runs 3] [--rounds 7] [--samples 4]
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench import occlusion
from bench.accuracy_cases import (
    KNOBS,
    Row,
    cases,
    export_precision,
    front,
    knob_quality,
    measure,
    write_plot,
)
from schemas.quality import PRESETS

DEFAULT_ASSETS = Path(__file__).resolve().parent.parent.parent / "shared" / "assets"


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``measure`` uses
    (each knob on each coarse case, one fine case: subdividing the others takes long; the
    occlusion section's scenes are bench/occlusion.py's):
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    fine = cases(assets, 16, ("fine",), ("teapot, sphere map (normal)",))
    out = [(f"{c.effect} — {c.tessellation}", c.doc, None) for c in fine]
    for c in cases(assets, 16, ("coarse",)):
        out += [(f"{c.effect}, {label}", {**c.doc, "quality": knob_quality(knob)}, None)
                for label, knob in KNOBS]  # fmt: skip
    return out


def table(rows: list[Row]) -> list[str]:
    out = [
        "| knob | samples | ms / frame (spread) | texel err max | texel err mean | RMSE"
        " | RMSE interior | PSNR dB | px off > 1/255 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    bold = front(rows)
    for i, r in enumerate(rows):
        name = f"**{r.knob}**" if i in bold else r.knob
        if r.same_as:
            name += f" (≡ {r.same_as})"
        interior = "n/a" if r.rmse_interior != r.rmse_interior else f"{r.rmse_interior:.5f}"
        ms = f"{r.ms:.1f} ({r.ms_lo:.1f}–{r.ms_hi:.1f})"
        out.append(
            f"| {name} | {r.samples} | {ms} | {r.texel_max:.4f} | {r.texel_mean:.4f}"
            f" | {r.rmse:.5f} | {interior} | {r.psnr:.1f} | {r.off_pct:.1f}% |"
        )
    return out


KEPT = re.compile(r"<!-- (?P<name>[a-z_]+): [^>]*-->.*?<!-- /(?P=name) -->", re.S)


def kept(path: Path, made: str) -> list[str]:
    """The sections of the old doc that other benchmarks (or people) keep between markers
    (``<!-- name: … -->`` … ``<!-- /name -->``) and this one does not write: carried over."""
    if not path.exists():
        return []
    return [
        m.group(0)
        for m in KEPT.finditer(path.read_text())
        if f"<!-- {m.group('name')}:" not in made
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="texgen bench accuracy", description=__doc__)
    ap.add_argument("--assets", type=Path, default=DEFAULT_ASSETS)
    ap.add_argument("--size", type=int, default=256, help="output side in pixels")
    ap.add_argument("--runs", type=int, default=3, help="timed frames per knob per round")
    ap.add_argument(
        "--rounds", type=int, default=7, help="rounds over every knob of a case (interleaved)"
    )
    ap.add_argument("--samples", type=int, default=4, help="reference samples per pixel side")
    ap.add_argument("--out", type=Path, default=Path("docs"))
    ap.add_argument("-q", "--quiet", action="store_true")
    ap.add_argument(
        "--knobs",
        help="knob labels, ';' between them (e.g. 'balanced;anisotropy=4'): print only their rows"
        " for each case, as markdown; writes nothing",
    )
    ap.add_argument("--cases", help="with --knobs: case names, ';' between them")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="a smoke run: the first case only, no occlusion section; writes nothing",
    )
    args = ap.parse_args(argv)
    began = time.perf_counter()
    if not args.assets.is_dir():
        print(f"error: no assets at {args.assets} (--assets DIR)", file=sys.stderr)
        return 2
    from renderer.gl.context import get_context, renderer_string

    gl = renderer_string(get_context())

    def log(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr)

    if args.knobs:
        only = args.knobs.split(";")
        effects = tuple(args.cases.split(";")) if args.cases else None
        for case in cases(args.assets, args.size, ("coarse",), effects):
            rows, ref_ms = measure(case, args.runs, args.samples, log, args.rounds, only)
            print(f"\n### {case.effect} — {case.tessellation} (reference {ref_ms:.0f} ms)\n")
            print("\n".join(table(rows)))
        return 0
    all_rows: list[Row] = []
    sections: list[str] = []
    precision: list[str] = []
    for case in cases(args.assets, args.size)[: 1 if args.quick else None]:
        log(f"{case.effect} — {case.tessellation}")
        rows, ref_ms = measure(case, args.runs, args.samples, log, args.rounds)
        all_rows += rows
        verts = len(case.doc["mesh"]["positions"]) if "positions" in case.doc["mesh"] else None
        sections += [
            f"### {case.effect} — {case.tessellation}",
            "",
            f"Reference: {args.samples}×{args.samples} samples per pixel, {ref_ms:.0f} ms."
            + (f" {verts} vertices." if verts else " The asset as loaded."),
            "",
            *table(rows),
            "",
        ]
        p = export_precision(case, args.runs)
        precision.append(
            f"| {case.effect} — {case.tessellation} | {int(p['vertices'])} | {p['f64_ms']:.2f}"
            f" | {p['f32_ms']:.2f} | {p['f32_texel_max']:.2e} |"
        )
    if args.quick:
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    plotted = write_plot(all_rows, args.out / "accuracy-cost.png")
    occluded = occlusion.section(args.assets, args.size, args.runs * args.rounds // 3, log)
    knobs = ", ".join(f"`{k}`" for k, _ in KNOBS)
    doc = [
        "# What accuracy costs",
        "",
        f"Measured on {gl}, {os.cpu_count()} cores, {dt.date.today().isoformat()},"
        f" {args.size}² frames, {args.rounds} rounds × {args.runs} frames per knob. Reproduce:"
        f" `.venv/bin/texgen bench accuracy --size {args.size} --runs {args.runs}"
        f" --rounds {args.rounds} --samples {args.samples}` (or `python bench/accuracy.py`),"
        f" with `../shared/assets`; it took {(time.perf_counter() - began) / 60:.0f} min here."
        " The machine is shared: another process may have loaded it during the run, which the"
        " spreads show.",
        "",
        "Each row changes one knob from `balanced` (4× MSAA, per-vertex texgen, each layer's"
        f" own filter: trilinear here), then the presets. Knobs: {knobs}.",
        "",
        "- **ms / frame**: draw + finish + read-back of one frame (supersampling's downsample"
        " included). The knobs of a case are timed interleaved: every knob's job is set up,"
        f" then {args.rounds} rounds each time {args.runs} frames of every knob in turn (the"
        " order rotated each round), so a load from outside falls on every knob alike. The"
        " figure is the median of all its frames; **(spread)** is the lowest and the highest"
        " of its round medians. Two knobs whose spreads overlap are not told apart by time.",
        "- **texel err**: per-pixel (s, t) the GPU sampled (a probe program writes them) against"
        " the reference's, in texels of the layer's texture, on pixels where both drew the same"
        " triangle and the layer applies (a projector's q > ε, front-facing); along an axis"
        " whose coordinate wraps by itself (an equirect map's s), the short way round. An"
        " environment layer's (s, t) is within its cube"
        " face: where the per-vertex direction and the per-pixel one fall on different faces"
        " the max measures across two faces (it says a face changed, not how far the direction"
        " moved); the mean and the RMSE are the figures to read there.",
        "- **RMSE / PSNR**: linear RGB against the reference frame; **RMSE interior** leaves out"
        " pixels that are not inside a 3 × 3 block of one triangle (what is left is texgen and"
        " filtering, not coverage; n/a where triangles are about a pixel);"
        " **px off**: pixels with any channel more than 1/255 away.",
        "- **The reference** (`renderer/reference.py`) takes only visibility from GL; it"
        " interpolates in float64, computes texgen per sample and samples the float32 texture"
        " in float64 with the layer's filter (trilinear: level from the derivative over one"
        " output pixel), averaging the samples. It is isotropic and filters at the output"
        " pixel's scale, so anisotropy and supersampling (which select finer mip levels)"
        " read as *further* from it: they are sharper, not closer to this reference.",
        "- Bold rows are on the Pareto front of their case: no other knob is as close and"
        " faster beyond its spread, or closer and not slower beyond its spread (so knobs whose"
        " time differs by noise alone are not ranked by it); RMSEs equal to the five decimals"
        " shown count as equal, and a row ≡ another is ranked as that one.",
        "- **(≡ knob)**: the frame is bit-identical to that knob's (read back as float).",
        "- **samples** is what the driver gave (GL_SAMPLES of the target), not what was asked:"
        " llvmpipe offers 4 at most and turns a request for 2 into 4, so on this machine"
        " `msaa=2` and `msaa=8` render exactly as `balanced` does (≡): their ms differ from"
        " `balanced`'s by noise alone, and their spreads overlap it.",
        "",
        "Presets (rows `draft` and `exact` below; `balanced` is the baseline row):",
        "",
        *[
            f"- `{name}`: {', '.join(f'{k}={v}' for k, v in k.model_dump().items())}"
            for name, k in PRESETS.items()
        ],
        "",
        "`draft` buys speed with one sample per pixel and bilinear filtering without mipmaps"
        " (aliasing on minified textures); `balanced` adds 4× MSAA and each layer's own filter;"
        " `exact` adds per-pixel texgen, 2× supersampling and 16× anisotropy: the per-pixel"
        " texgen is what removes the coarse-mesh sphere-map error, the rest sharpens.",
        "",
        "![error against time](accuracy-cost.png)" if plotted else "(matplotlib missing: no plot)",
        "",
        "## Per case",
        "",
        *sections,
        "## coords_precision (the exported coordinates)",
        "",
        "| case | vertices | f64 ms | f32 ms | f32 error, texels (max) |",
        "|---|---|---|---|---|",
        *precision,
        "",
        *occluded,
        "",
    ]
    text = "\n".join(doc)
    text += "".join(f"\n{block}\n" for block in kept(args.out / "accuracy-cost.md", text))
    (args.out / "accuracy-cost.md").write_text(text)
    log(f"wrote {args.out / 'accuracy-cost.md'}" + (" and the plot" if plotted else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
