"""``texgen sweep``: a sweep rendered here, without the service — each cell into its own
folder, then the contact sheet (the same cells, labels and sheet as ``POST /v1/sweeps``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from renderer.pipeline import frame_name
from renderer.render import render_scene
from renderer.sheet import contact_sheet
from schemas.sweeps import SweepRequest, cell_scenes, combinations, label


def split_values(text: str) -> list[str]:
    """``a,[1,2],"x,y"`` → ``a``, ``[1,2]``, ``"x,y"``: commas inside brackets, braces or
    quotes do not split."""
    out, depth, quoted, start = [], 0, False, 0
    for i, ch in enumerate(text):
        if ch == '"' and (i == 0 or text[i - 1] != "\\"):
            quoted = not quoted
        elif not quoted and ch in "[{":
            depth += 1
        elif not quoted and ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0 and not quoted:
            out.append(text[start:i])
            start = i + 1
    out.append(text[start:])
    return out


def parse_vary(arg: str) -> dict[str, Any]:
    """``POINTER=V1,V2,…``; each value is JSON where it parses (``12``, ``[1,2,3]``,
    ``true``), else a string (``normal``)."""
    pointer, sep, values = arg.partition("=")
    if not sep or not values:
        raise ValueError(f"--vary {arg!r}: expected POINTER=V1,V2,…")
    parsed: list[Any] = []
    for v in split_values(values):
        try:
            parsed.append(json.loads(v))
        except json.JSONDecodeError:
            parsed.append(v)
    return {"pointer": pointer, "values": parsed}


def run_sweep(request: SweepRequest, out: Path, png_compression: int = 1) -> dict[str, Any]:
    """Render every cell into ``out/cell_KK/`` and write ``out/sheet.png`` and
    ``out/sweep.json`` (each cell's values, label, folder, timings and QA)."""
    scenes = cell_scenes(request)
    out.mkdir(parents=True, exist_ok=True)
    cells = []
    for k, (scene, cell) in enumerate(zip(scenes, combinations(request), strict=True)):
        folder = out / f"cell_{k:02d}"
        report = render_scene(scene, folder, png_compression=png_compression)
        cells.append(
            {
                "index": k,
                "values": [{"pointer": p, "value": v} for p, v in cell],
                "label": label(cell),
                "folder": folder.name,
                "timings_ms": report["timings_ms"],
                "qa": report["layers"],
            }
        )
    frames = [out / c["folder"] / frame_name(0, "png") for c in cells]
    columns = len(request.vary[-1].values)
    contact_sheet(frames, [c["label"] for c in cells], columns).save(out / "sheet.png")
    summary = {"columns": columns, "cells": cells}
    (out / "sweep.json").write_text(json.dumps(summary, indent=2))
    return summary
