"""What accuracy costs: each quality knob's median milliseconds per frame against its error
from the reference renderer (``renderer.reference``), on real assets.

The knobs of a case are timed interleaved: every knob's job is set up first, then ``rounds``
rounds each draw ``runs`` frames of every knob in turn (the order rotated each round), so a
load from outside the benchmark falls on every knob alike; each knob reports the median of
all its frames and the lowest and highest of its round medians (the spread a reader needs to
tell a difference from noise).

Used by ``texgen bench accuracy`` / ``bench/accuracy.py``, which write
``docs/accuracy-cost.md`` and ``docs/accuracy-cost.png``.
"""

from __future__ import annotations

import base64
import functools
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from renderer.inputs import load_inputs
from renderer.reference import psnr, reference_coords, render_reference
from schemas import parse_scene
from schemas.scene import Scene

F64 = NDArray[np.float64]

# One knob changed at a time from `balanced`, then the presets.
KNOBS: list[tuple[str, dict[str, Any]]] = [
    ("balanced", {}),
    ("texgen_stage=fragment", {"texgen_stage": "fragment"}),
    ("projective_divide=vertex", {"projective_divide": "vertex"}),
    ("msaa=0", {"msaa": 0}),
    ("msaa=2", {"msaa": 2}),
    ("msaa=8", {"msaa": 8}),
    ("supersample=2", {"supersample": 2}),
    ("supersample=4", {"supersample": 4}),
    ("filter=nearest", {"filter": "nearest"}),
    ("filter=linear", {"filter": "linear"}),
    ("anisotropy=4", {"anisotropy": 4}),
    ("anisotropy=16", {"anisotropy": 16}),
    # llvmpipe's own anisotropic filter, which the default (isotropic there) leaves out
    (
        "anisotropy=4 driver",
        {"anisotropy": 4, "software_anisotropy": "driver"},
    ),
    ("draft", {"preset": "draft"}),
    ("exact", {"preset": "exact"}),
]


@dataclass
class Case:
    """One effect on one asset at one tessellation."""

    effect: str
    tessellation: str
    doc: dict[str, Any]
    t: float = 0.0


@dataclass
class Row:
    case: str
    knob: str
    ms: float
    texel_max: float
    texel_mean: float
    rmse: float
    rmse_interior: float
    psnr: float
    off_pct: float
    samples: int = 0
    ms_lo: float = 0.0  # the lowest and highest round median
    ms_hi: float = 0.0
    same_as: str | None = None  # an earlier knob whose frame is bit-identical to this one's
    extra: dict[str, Any] = field(default_factory=dict)


def b64(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode()


def subdivided(doc_mesh: dict[str, Any]) -> dict[str, Any]:
    """The mesh split once (each triangle into four, midpoints interpolated): the fine
    tessellation of the same surface."""
    import trimesh

    from renderer.meshes import load_mesh
    from schemas import Limits
    from schemas.mesh import FileMesh

    mesh = load_mesh(FileMesh.model_validate(doc_mesh), Limits())
    attrs: dict[str, F64] = {"normals": mesh.normals}
    if mesh.uvs is not None:
        attrs["uvs"] = mesh.uvs
    v, f, a = trimesh.remesh.subdivide(  # type: ignore[no-untyped-call]
        mesh.positions, mesh.indices, vertex_attributes=attrs
    )
    n = a["normals"]
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    # JSON lists: a scene is validated from its JSON text (DESIGN §11)
    out: dict[str, Any] = {"positions": v.tolist(), "normals": n.tolist(), "indices": f.tolist()}
    if "uvs" in a:
        out["uvs"] = a["uvs"].tolist()
    return out


def cases(
    assets: Path,
    size: int,
    tessellations: tuple[str, ...] = ("coarse", "fine"),
    effects: tuple[str, ...] | None = None,
) -> list[Case]:
    """Every case, or those of ``effects`` (names such as "spot, scrolling UVs") at
    ``tessellations``."""
    m, t = assets / "meshes", assets / "textures"
    output = {"width": size, "height": size, "formats": ["exr"], "texcoords": "none"}
    camera = {"eye": [0.0, 0.4, 2.6], "target": [0, 0, 0], "fov_y_deg": 40}
    pano = {"sphere_map_from": {"data": b64(t / "pisa.jpg")}, "size": 256}
    specs = [
        (
            "spot, scrolling UVs",
            {"data": b64(m / "spot.obj"), "format": "obj"},
            {"tex": {"data": b64(t / "spot_texture.png")}},
            {"effect": "matrix", "texture": "tex", "scroll_per_s": [0.1, 0.05]},
            {"rotate_deg": [0, 200, 0], "scale": [1.6, 1.6, 1.6]},
            0.37,
        ),
        (
            "bunny, projector",
            {"data": b64(m / "stanford-bunny.obj"), "format": "obj"},
            {"tex": {"data": b64(t / "field.jpg")}},
            {
                "effect": "projector",
                "texture": "tex",
                "eye": [1.2, 1.6, 1.8],
                "target": [0, 0, 0],
                "fov_y_deg": 30,
                "backface": "normal",
            },
            {"scale": [11, 11, 11], "translate": [0.2, -1.1, 0]},
            0.0,
        ),
        (
            "teapot, sphere map (normal)",
            {"data": b64(m / "teapot.obj"), "format": "obj"},
            {"env": pano},
            {"effect": "sphere_map", "texture": "env", "mode": "normal"},
            {"scale": [0.45, 0.45, 0.45], "translate": [0, -0.6, 0]},
            0.0,
        ),
        (
            "teapot, sphere map (reflection)",
            {"data": b64(m / "teapot.obj"), "format": "obj"},
            {"env": pano},
            {"effect": "sphere_map", "texture": "env", "mode": "reflection"},
            {"scale": [0.45, 0.45, 0.45], "translate": [0, -0.6, 0]},
            0.0,
        ),
        (
            "teapot, environment (cube)",
            {"data": b64(m / "teapot.obj"), "format": "obj"},
            {
                "pano": {"data": b64(t / "pisa.jpg")},
                "env": {"convert": "pano", "from": "equirect", "to": "cube", "size": 128},
            },
            {"effect": "environment", "texture": "env", "mapping": "cube"},
            {"scale": [0.45, 0.45, 0.45], "translate": [0, -0.6, 0]},
            0.0,
        ),
        (
            "teapot, environment (equirect)",
            {"data": b64(m / "teapot.obj"), "format": "obj"},
            {"pano": {"data": b64(t / "pisa.jpg")}},
            {"effect": "environment", "texture": "pano", "mapping": "equirect"},
            {"scale": [0.45, 0.45, 0.45], "translate": [0, -0.6, 0]},
            0.0,
        ),
    ]
    out = []
    for name, mesh, textures, layer, model, at in specs:
        if effects is not None and name not in effects:
            continue
        for tess in tessellations:
            doc = {
                "mesh": mesh if tess == "coarse" else subdivided(mesh),
                "model": model,
                "camera": camera,
                "textures": textures,
                "layers": [layer],
                "output": output,
            }
            out.append(Case(name, tess, doc, at))
    return out


def knob_quality(knob: dict[str, Any]) -> Any:
    if "preset" in knob:
        return knob["preset"]
    return {"msaa": 4, **knob}


def frame_ms(job: Any, t: float, runs: int) -> list[float]:
    """One untimed frame, then ``runs`` frames timed (draw + finish + read-back), in ms."""
    job.draw(t)
    job.finish()
    job.read()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        job.draw(t)
        job.finish()
        job.read()
        times.append((time.perf_counter() - start) * 1e3)
    return times


def time_frames(job: Any, t: float, runs: int) -> float:
    return statistics.median(frame_ms(job, t, runs))


def interleaved_ms(
    makers: list[Callable[[], Any]], t: float, runs: int, rounds: int
) -> list[tuple[float, float, float]]:
    """Per job maker: (median ms over all ``rounds × runs`` frames, lowest round median,
    highest round median). Each round makes every job in turn (starting one later each
    round), draws one untimed frame, times ``runs`` frames (draw + finish + read-back) and
    releases it: a job binds its textures and samplers to the units once, when it is made,
    so two jobs alive at once would draw with the later one's samplers."""
    frames: list[list[float]] = [[] for _ in makers]
    medians: list[list[float]] = [[] for _ in makers]
    for r in range(rounds):
        for k in range(len(makers)):
            i = (k + r) % len(makers)
            job = makers[i]()
            try:
                times = frame_ms(job, t, runs)
            finally:
                job.release()
            frames[i] += times
            medians[i].append(statistics.median(times))
    return [(statistics.median(f), min(m), max(m)) for f, m in zip(frames, medians, strict=True)]


def measure(
    case: Case,
    runs: int,
    samples: int,
    log: Callable[[str], None] = lambda _: None,
    rounds: int = 5,
    only: list[str] | None = None,
) -> tuple[list[Row], float]:
    from renderer.effects.registry import effect_of
    from renderer.gl.context import get_context
    from renderer.gl.draw import JobGL
    from renderer.gl.programs import program_cache

    base = parse_scene(case.doc)
    inputs = load_inputs(base)
    ctx = get_context()
    start = time.perf_counter()
    ref = render_reference(base, inputs.env, case.t, samples=samples)
    ref_st, ref_ids, inner = reference_coords(base, inputs.env, case.t, 0)
    ref_ms = (time.perf_counter() - start) * 1e3
    tex = inputs.env.textures[base.layers[0].texture]
    size = np.array([tex.width, tex.height], dtype=np.float64)
    knobs = [
        (label, knob)
        for label, knob in KNOBS
        if (only is None or label in only)
        and ("projective_divide" not in knob or base.layers[0].effect == "projector")
    ]
    scenes: list[Scene] = [
        parse_scene({**case.doc, "quality": knob_quality(knob)}) for _, knob in knobs
    ]
    makers = [
        functools.partial(JobGL.for_scene, ctx, program_cache(ctx), scene, inputs.env)
        for scene in scenes
    ]
    timings = interleaved_ms(makers, case.t, runs, rounds)
    outputs = []
    for make in makers:
        job = make()
        try:
            job.draw(case.t)
            job.finish()
            frame = job.read().astype(np.float64)
            st, gl_ids = job.probe(case.t, 0)
            outputs.append((frame, st, gl_ids, job.samples_used))
        finally:
            job.release()
    rows = []
    for k, ((label, _), (ms, lo, hi), (frame, st, gl_ids, used)) in enumerate(
        zip(knobs, timings, outputs, strict=True)
    ):
        same = next((knobs[j][0] for j in range(k) if np.array_equal(outputs[j][0], frame)), None)
        # same triangle at the pixel centre, and the layer applies there
        keep = (gl_ids == ref_ids) & (ref_ids >= 0) & np.isfinite(ref_st).all(axis=-1)
        step = st - ref_st
        for axis, wraps in enumerate(effect_of(base.layers[0]).periodic(base.layers[0])):
            if wraps:  # the coordinate wraps by itself: the short way round
                step[..., axis] -= np.round(step[..., axis])
        texel = np.linalg.norm(step * size, axis=-1)[keep]
        diff = frame[..., :3] - ref.image[..., :3]
        rmse = float(np.sqrt((diff**2).mean()))
        # interior: a 3 × 3 neighbourhood of one triangle; too few such pixels on meshes
        # whose triangles are about a pixel: reported as NaN ("n/a")
        enough = inner.sum() >= 0.01 * (ref_ids >= 0).sum()
        rmse_in = float(np.sqrt((diff[inner] ** 2).mean())) if enough else float("nan")
        off = float((np.abs(diff).max(axis=-1) > 1 / 255).mean() * 100)
        rows.append(
            Row(
                f"{case.effect} — {case.tessellation}",
                label,
                ms,
                float(texel.max()) if texel.size else 0.0,
                float(texel.mean()) if texel.size else 0.0,
                rmse,
                rmse_in,
                psnr(rmse),
                off,
                used,
                ms_lo=lo,
                ms_hi=hi,
                same_as=same,
            )
        )
        log(
            f"  {label:26s} {ms:8.2f} ms ({lo:.2f}–{hi:.2f})  rmse {rmse:.5f}"
            f"  texels {rows[-1].texel_mean:.4f}" + (f"  ≡ {same}" if same else "")
        )
    return rows, ref_ms


# --------------------------------------------------------------------------- report


def pareto(points: list[tuple[float, float, float]]) -> list[int]:
    """Indices of the points (lowest ms, highest ms, error) that no other point beats: j
    beats i where it is no worse in error and faster beyond doubt (its highest ms below i's
    lowest), or lower in error and not slower beyond doubt (its lowest ms not above i's
    highest). Two knobs whose spreads overlap are not told apart by time."""

    def beats(j: int, i: int) -> bool:
        (lo_j, hi_j, e_j), (lo_i, hi_i, e_i) = points[j], points[i]
        return (e_j <= e_i and hi_j < lo_i) or (e_j < e_i and lo_j <= hi_i)

    n = len(points)
    return [i for i in range(n) if not any(beats(j, i) for j in range(n) if j != i)]


RMSE_DIGITS = 5  # as the table prints it: errors equal to that precision are equal


def front(rows: list[Row]) -> set[int]:
    """Indices of the rows on the Pareto front (``pareto`` of their spreads and RMSE to
    ``RMSE_DIGITS``). A row whose frame is bit-identical to an earlier knob's is the same
    point: it is ranked as that one, not on its own timing."""
    first = {(r.case, r.knob): i for i, r in enumerate(rows)}
    distinct = [i for i, r in enumerate(rows) if r.same_as is None]
    points = [(rows[i].ms_lo, rows[i].ms_hi, round(rows[i].rmse, RMSE_DIGITS)) for i in distinct]
    on = {distinct[k] for k in pareto(points)}
    return {i for i, r in enumerate(rows) if (first[(r.case, r.same_as)] if r.same_as else i) in on}


def export_precision(case: Case, runs: int) -> dict[str, float]:
    """``coords_precision``: the export's time and its largest error (texels) in f32."""
    from renderer import export

    scene = parse_scene(case.doc)
    inputs = load_inputs(scene)
    layers = list(scene.layers)
    tex = inputs.env.textures[layers[0].texture]
    out: dict[str, float] = {}
    coords = {}
    for prec in ("f64", "f32"):
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            coords[prec] = export.compute(layers, inputs.env, [case.t], prec)
            times.append((time.perf_counter() - start) * 1e3)
        out[f"{prec}_ms"] = statistics.median(times)
    names = coords["f64"][0].components
    a = coords["f64"][0].coords[0].astype(np.float64)
    b = coords["f32"][0].coords[0].astype(np.float64)
    if "q" in names:  # projector: compare the divided (s, t)
        a = a[:, :2] / np.where(np.abs(a[:, 3:4]) > 1e-12, a[:, 3:4], 1.0)
        b = b[:, :2] / np.where(np.abs(b[:, 3:4]) > 1e-12, b[:, 3:4], 1.0)
    else:  # (s, t) where the coordinates hold more (an environment's map coordinates)
        k = names.index("s")
        a, b = a[:, k : k + 2], b[:, k : k + 2]
    valid = coords["f64"][0].valid[0]
    err = np.linalg.norm((a - b) * np.array([tex.width, tex.height]), axis=1)[valid]
    out["f32_texel_max"] = float(err.max()) if err.size else 0.0
    out["vertices"] = float(len(inputs.mesh.positions))
    return out


def write_plot(rows: list[Row], path: Path) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(9, 6), dpi=110)
    effects = sorted({r.case.split(" — ")[0] for r in rows})
    for k, effect in enumerate(effects):
        mine = [r for r in rows if r.case.split(" — ")[0] == effect]
        colour = f"C{k}"
        pts = [(r.ms, r.rmse) for r in mine]
        ax.errorbar(
            [p[0] for p in pts],
            [p[1] for p in pts],
            xerr=[[r.ms - r.ms_lo for r in mine], [r.ms_hi - r.ms for r in mine]],
            fmt="o",
            ms=4,
            color=colour,
            alpha=0.6,
            elinewidth=0.8,
            label=effect,
        )
        on = sorted(front(mine), key=lambda i: pts[i][0])
        ax.plot([pts[i][0] for i in on], [pts[i][1] for i in on], color=colour, lw=1.5)
        for i in on:
            ax.annotate(
                mine[i].knob,
                pts[i],
                fontsize=6,
                color=colour,
                xytext=(3, 3),
                textcoords="offset points",
            )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median ms per frame (llvmpipe)")
    ax.set_ylabel("RMSE of linear RGB against the reference")
    ax.set_title("What accuracy costs: each knob, coarse and fine meshes (lines: Pareto front)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True
