"""``texgen``: render, texcoords, example, sweep, convert, schema.

Exit codes: 0 ok, 1 failure, 2 bad input."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from renderer import example_scenes
from schemas import Scene, SceneError, parse_scene_json, scene_json_schema

__all__ = ["SceneError", "main", "parser"]

EXAMPLES = example_scenes.names()


def _read_scene(path: str) -> Scene:
    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text()
    except OSError as exc:
        raise SceneError.at("", f"cannot read {path}: {exc.strerror}") from None
    return parse_scene_json(text)


def _print_errors(exc: SceneError) -> None:
    for err in exc.errors:
        print(f"error: {err.pointer or '/'}: {err.message}", file=sys.stderr)


def cmd_render(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn
    from rich.table import Table

    from renderer.render import render_scene

    scene = _read_scene(args.scene)
    console = Console(stderr=True)
    show = len(scene.times()) > 1 and not args.quiet
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        disable=not show,
    ) as bar:
        task = bar.add_task("rendering", total=len(scene.times()))
        report = render_scene(
            scene,
            Path(args.out),
            png_compression=args.png_compression,
            progress=lambda done, total: bar.update(task, completed=done),
        )
    if not args.quiet:
        table = Table(title=f"texgen render → {args.out}")
        table.add_column("phase")
        table.add_column("ms", justify="right")
        for phase, ms in report["timings_ms"].items():
            table.add_row(phase, f"{ms:.1f}")
        console.print(table)
        layers = Table(title="layers")
        for col in ("#", "effect", "coverage %", "masked vertices"):
            layers.add_column(col)
        for lay in report["layers"]:
            layers.add_row(
                str(lay["index"]),
                lay["effect"],
                f"{lay['coverage_pct']:.1f}",
                f"{lay['masked_vertices']}/{lay['vertices']}",
            )
        console.print(layers)
        f = report["frames"]
        console.print(
            f"{f['requested']} frames ({f['rendered']} rendered, {f['reused']} reused)"
            f" on {report['gl_renderer']}"
        )
    return 0


def cmd_texcoords(args: argparse.Namespace) -> int:
    from renderer.render import texcoords_only

    out = Path(args.out)
    if out.suffix not in (".npz", ".json"):
        print("error: -o must end in .npz or .json", file=sys.stderr)
        return 2
    scene = _read_scene(args.scene)
    info = texcoords_only(scene, out)
    if not args.quiet:
        print(
            f"wrote {out}: {len(scene.layers)} layers × {info['vertices']} vertices",
            file=sys.stderr,
        )
    return 0


def cmd_example(args: argparse.Namespace) -> int:
    sys.stdout.write(example_scenes.text(args.name))
    return 0


BENCH = Path(__file__).resolve().parent.parent / "bench"


def cmd_bench(args: argparse.Namespace) -> int:
    """A thin entry point: the benchmark lives in ``bench/`` of the source tree."""
    import runpy

    script = BENCH / f"{args.which}.py"
    if not script.is_file():
        print(f"texgen: {script} not found: benchmarks run from a source checkout", file=sys.stderr)
        return 2
    sys.argv = [str(script), *args.rest]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from renderer.sweep import parse_vary, run_sweep
    from schemas.sweeps import parse_sweep

    try:
        vary = [parse_vary(v) for v in args.vary]
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    text = sys.stdin.read() if args.scene == "-" else Path(args.scene).read_text()
    try:
        scene = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError.at("", f"not valid JSON: {exc}") from None
    summary = run_sweep(parse_sweep({"scene": scene, "vary": vary}), Path(args.out))
    if not args.quiet:
        print(f"{len(summary['cells'])} cells → {Path(args.out) / 'sheet.png'}", file=sys.stderr)
    return 0


def cmd_convert(args: argparse.Namespace) -> int:
    from renderer.envfiles import convert_file

    written = convert_file(
        args.input,
        args.out,
        args.from_,
        args.to,
        size=args.size,
        linear=args.linear,
        float32=args.float,
    )
    if not args.quiet:
        print(f"wrote {', '.join(str(p) for p in written)}", file=sys.stderr)
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(scene_json_schema(), indent=2))
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="texgen", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a scene to frames, coordinates and a report")
    r.add_argument("scene", help="scene JSON file, or - for standard input")
    r.add_argument("-o", "--out", required=True, help="output directory")
    r.add_argument(
        "--png-compression",
        type=int,
        default=1,
        choices=range(10),
        metavar="0-9",
        help="1 (default): fpng for 8-bit frames, the fastest; 0 and 2–9: zlib at that level",
    )
    r.add_argument("-q", "--quiet", action="store_true")
    r.set_defaults(func=cmd_render)
    t = sub.add_parser("texcoords", help="texture coordinates only (numpy, no GL)")
    t.add_argument("scene")
    t.add_argument("-o", "--out", required=True, help="FILE.npz or FILE.json")
    t.add_argument("-q", "--quiet", action="store_true")
    t.set_defaults(func=cmd_texcoords)
    e = sub.add_parser("example", help="print a ready scene")
    e.add_argument("name", choices=EXAMPLES)
    e.set_defaults(func=cmd_example)
    w = sub.add_parser("sweep", help="render a scene once per combination of values")
    w.add_argument("scene", help="scene JSON file, or - for standard input")
    w.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="POINTER=V1,V2",
        help="a JSON pointer into the scene and its values (JSON where they parse); repeatable",
    )
    w.add_argument("-o", "--out", required=True, help="output directory")
    w.add_argument("-q", "--quiet", action="store_true")
    w.set_defaults(func=cmd_sweep)
    c = sub.add_parser(
        "convert", help="resample an environment map between layouts (float64, area-averaged)"
    )
    layouts = ["equirect", "cube", "dual_paraboloid", "sphere"]
    c.add_argument("input", help="image file; a cube map: a path with {face} (px, nx, …)")
    c.add_argument("-o", "--out", required=True, help=".png or .exr; a cube map: with {face}")
    c.add_argument("--from", dest="from_", required=True, choices=layouts)
    c.add_argument("--to", required=True, choices=layouts)
    c.add_argument(
        "--size",
        type=int,
        help="face side (cube), side (sphere) or height (2:1 maps);"
        " default: about the input's texel count",
    )
    c.add_argument("--linear", action="store_true", help="8/16-bit input is linear, not sRGB")
    c.add_argument("--float", action="store_true", help="EXR output as 32-bit float, not half")
    c.add_argument("-q", "--quiet", action="store_true")
    c.set_defaults(func=cmd_convert)
    s = sub.add_parser("schema", help="print the scene's JSON Schema")
    s.set_defaults(func=cmd_schema)
    b = sub.add_parser("bench", help="benchmarks that write reports")
    b.add_argument("which", choices=["accuracy"], help="accuracy: docs/accuracy-cost.md and .png")
    b.add_argument("rest", nargs=argparse.REMAINDER, help="options of that benchmark (--help)")
    b.set_defaults(func=cmd_bench)
    return p


def main(
    argv: list[str] | None = None, make_parser: Callable[[], argparse.ArgumentParser] = parser
) -> int:
    """Run a command; ``make_parser`` lets ``service.cli`` add its commands to these."""
    args: Any = make_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except SceneError as exc:
        _print_errors(exc)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a failure while running: one line, no traceback
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
