"""The hard cases of DESIGN §8 in Mesa's fixed-function pipeline (glTexGen, PyOpenGL
compatibility context: bench/stability_ff.py) beside Texgen, on llvmpipe. Writes
docs/stability.md.

Each case draws the same geometry with a ramp texture (red = s, green = t, alpha = 1; border
and background alpha 0) so the coordinate each pixel sampled can be read back from its colour,
and compares it with the float64 reference coordinates (renderer/reference.py).

    .venv/bin/python bench/stability.py [--size 96] [--out docs]
"""

from __future__ import annotations

import argparse
import base64
import datetime as dt
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

from renderer import transforms as tf
from renderer.effects.matrix import uv_matrix
from renderer.effects.projector import projector_matrices
from renderer.encode import read_image, write_exr
from renderer.inputs import load_inputs
from renderer.reference import reference_coords
from renderer.render import render_scene
from schemas import Limits, SceneError, parse_scene

RAMP = 256


def ramp() -> np.ndarray:
    c = (np.arange(RAMP) + 0.5) / RAMP
    s, t = np.meshgrid(c, c)
    return np.stack([s, t, np.zeros_like(s), np.ones_like(s)], -1)[::-1].astype(np.float32)


def ramp_b64() -> str:
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "r.exr"
        write_exr(p, ramp(), pixel_type="float")
        return base64.b64encode(p.read_bytes()).decode()


def grid(n: int, half: float, centre=(0.0, 0.0, 0.0), plane: str = "xy") -> dict[str, Any]:
    c = np.linspace(-half, half, n)
    a, b = np.meshgrid(c, c)
    zero = np.zeros(n * n)
    if plane == "xy":
        pos = np.stack([a.ravel(), b.ravel(), zero], -1)
        nrm = np.tile([0.0, 0.0, 1.0], (n * n, 1))
    else:  # xz floor, facing +y
        pos = np.stack([a.ravel(), zero, -b.ravel()], -1)
        nrm = np.tile([0.0, 1.0, 0.0], (n * n, 1))
    pos = pos + np.array(centre)
    uv = np.stack([(a.ravel() + half) / (2 * half), (b.ravel() + half) / (2 * half)], -1)
    idx = []
    for j in range(n - 1):
        for i in range(n - 1):
            k = j * n + i
            idx += [[k, k + 1, k + n + 1], [k, k + n + 1, k + n]]
    # JSON lists: a scene is validated from its JSON text (DESIGN §11), as a request is
    return {"positions": pos.tolist(), "normals": nrm.tolist(), "uvs": uv.tolist(), "indices": idx}


def cases(size: int) -> list[dict[str, Any]]:
    tex = {"r": {"data": ramp_b64(), "linear": True}}
    out = {"width": size, "height": size, "formats": ["exr"], "texcoords": "none"}
    common = {"textures": tex, "output": out, "quality": {"msaa": 0}}
    proj_layer = {
        "effect": "projector",
        "texture": "r",
        "eye": [0.0, 0.5, 0.0],
        "target": [1.0, 0.5, 0.0],
        "up": [0, 1, 0],
        "fov_y_deg": 60,
        "backface": "none",
        "filter": "nearest",
        "combine": "replace",
    }
    floor_cam = {"eye": [0.0, 6.0, 0.01], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 60}
    sphere_cam = {"eye": [0.0, 0.0, 3.0], "target": [0, 0, 0], "fov_y_deg": 30}
    sm = {"effect": "sphere_map", "texture": "r", "filter": "nearest", "combine": "replace"}
    m_singular = grid(5, 0.4)
    m_singular["normals"] = [[1.0, 0.0, 0.0]] * 25  # r = (0, 0, -1) at the centre
    m_zero = grid(5, 0.4)
    m_zero["normals"] = [[0.0, 0.0, 0.0]] * 25
    far = 1e6
    return [
        {
            "name": "q < 0 and triangles straddling the projector plane",
            "doc": {
                **common,
                "mesh": grid(5, 3.0, plane="xz"),
                "camera": floor_cam,
                "layers": [proj_layer],
            },
            "mode": "eye_linear",
        },
        {
            "name": "sphere map at r = (0, 0, −1) (m = 0)",
            "doc": {
                **common,
                "mesh": m_singular,
                "camera": sphere_cam,
                "layers": [{**sm, "mode": "reflection"}],
            },
            "mode": "sphere_map",
        },
        {
            "name": "zero-length normals",
            "doc": {
                **common,
                "mesh": m_zero,
                "camera": sphere_cam,
                "layers": [{**sm, "mode": "reflection"}],
            },
            "mode": "sphere_map",
        },
        {
            "name": "singular model matrix (scale z = 0)",
            "doc": {
                **common,
                "mesh": {"builtin": "sphere", "subdivisions": 6},
                "model": {"scale": [1, 1, 0], "rotate_deg": [30, 20, 0]},
                "camera": sphere_cam,
                "layers": [{**sm, "mode": "reflection"}],
            },
            "mode": "sphere_map",
        },
        {
            "name": "scroll time 1e6 s",
            "doc": {
                **common,
                "mesh": grid(5, 1.0),
                "camera": sphere_cam,
                "frames": {"times": [1e6 + 0.123]},
                "layers": [
                    {
                        "effect": "matrix",
                        "texture": "r",
                        "filter": "nearest",
                        "combine": "replace",
                        "scroll_per_s": [0.1, 0.0],
                    }
                ],
            },
            "mode": "uv",
        },
        {
            "name": "coordinates 1e6 from the origin",
            "doc": {
                **common,
                "mesh": grid(9, 1.0, centre=(far, 0.0, 0.0)),
                "camera": {"eye": [far, 0.0, 3.0], "target": [far, 0, 0], "fov_y_deg": 45},
                "layers": [
                    {
                        **proj_layer,
                        "eye": [far + 0.3, 0.2, 2.0],
                        "target": [far, 0.0, 0.0],
                        "fov_y_deg": 50,
                    }
                ],
            },
            "mode": "eye_linear",
        },
    ]


STAGES = ("vertex", "fragment")


def staged(doc: dict[str, Any], stage: str) -> dict[str, Any]:
    """The case's scene with texgen computed at ``stage``."""
    return {**doc, "quality": {"msaa": 0, "texgen_stage": stage}}


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Limits | None]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    out: list[tuple[str, dict[str, Any], Limits | None]] = []
    for case in cases(16):
        out.append((case["name"], case["doc"], None))
        out += [(f"{case['name']}, {s} stage", staged(case["doc"], s), None) for s in STAGES]
    return out


def ff_inputs(case: dict[str, Any], size: int) -> dict[str, Any]:
    scene = parse_scene(case["doc"])
    inputs = load_inputs(scene)
    env = inputs.env
    mesh = inputs.mesh
    lay = scene.layers[0]
    modelview = env.view @ env.model
    if case["mode"] == "eye_linear":
        texmat, _, _ = projector_matrices(lay, env)  # maps centred object positions
        # the eye-space form: B·P·L·M·C⁻¹ · (V·M)⁻¹ — in float32 by Mesa, as a user would
        texmat = texmat @ np.linalg.inv(tf.translate(mesh.center)) @ np.linalg.inv(modelview)
    elif case["mode"] == "uv":
        t = scene.times()[0]
        a = uv_matrix(lay.model_copy(update={"address": "edge"}), t)  # unreduced: as glTranslate
        texmat = np.eye(4)
        texmat[:2, :2] = a[:2, :2]
        texmat[:2, 3] = a[:2, 2]
    else:
        texmat = np.eye(4)
    return {
        "positions": mesh.positions,
        "normals": mesh.normals,
        "uvs": mesh.uvs if mesh.uvs is not None else np.zeros((len(mesh.positions), 2)),
        "indices": mesh.indices,
        "modelview": modelview,
        "projection": env.proj,
        "texture": ramp(),
        "mode": case["mode"],
        "texmat": texmat,
        "filter": "nearest",
        "size": size,
    }


def metrics(frame: np.ndarray, truth: np.ndarray, ids: np.ndarray, mode: str) -> dict[str, Any]:
    finite = np.isfinite(frame).all(axis=-1)
    drawn = ids >= 0
    behind = drawn & ~np.isfinite(truth).all(axis=-1)  # q ≤ ε: the projector does not apply
    expected = drawn & ~behind  # where the texture should be sampled
    if mode == "eye_linear":  # border addressing: outside [0, 1]² the border is right
        with np.errstate(invalid="ignore"):
            expected &= ((truth >= 0) & (truth <= 1)).all(axis=-1)
    textured = finite & (frame[..., 3] > 0.5)
    delta = frame[..., :2] - truth
    if mode == "uv":  # repeat addressing: coordinates are equal modulo 1
        delta = np.mod(delta + 0.5, 1.0) - 0.5
    with np.errstate(invalid="ignore"):
        err = np.linalg.norm(delta * RAMP, axis=-1)
    ok = expected & textured
    return {
        "nonfinite": int((~finite).sum()),
        "holes": int((expected & ~textured).sum()),
        "textured_where_invalid": int((textured & behind).sum()),
        "invalid": int(behind.sum()),
        "err_p99": float(np.percentile(err[ok], 99)) if ok.any() else float("nan"),
        "err_max": float(err[ok].max()) if ok.any() else float("nan"),
        "compared": int(ok.sum()),
    }


def mirrored_rows(m_zero_case: dict[str, Any], zero_case: dict[str, Any]) -> list[str]:
    """Why Texgen's rows for the m = 0 grid and the zero-normal grid agree: the float64
    coordinates of one are the other's mirrored in s, and what differs is validity."""
    from renderer import export

    got = []
    for case in (m_zero_case, zero_case):
        scene = parse_scene(case["doc"])
        (coords,) = export.compute(list(scene.layers), load_inputs(scene).env, [0.0], "f64")
        got.append((coords.coords[0], coords.valid[0]))
    (a, valid_a), (b, valid_b) = got
    n = len(a)
    off = np.ones(n, bool)
    off[n // 2] = False  # the centre: both fall back to the same rim point, (1, 0.5)
    mirror = float(
        np.abs((1.0 - a[off, 0]) - b[off, 0]).max() + np.abs(a[off, 1] - b[off, 1]).max()
    )
    rim = float(0.5 - np.linalg.norm(np.vstack([a, b]) - 0.5, axis=1).min())
    return [
        "**Why Texgen's rows for m = 0 and for zero-length normals agree.** Both meshes are the"
        " same 5 × 5 grid, facing the camera on its axis. With normals (1, 0, 0) the reflection"
        " r = u − 2n(n·u) is (−u_x, u_y, u_z); with zero normals the normal term drops and r = u,"
        " the view vector itself: the same vector with x negated, so the float64 coordinates of"
        f" one are the other's mirrored, s ↦ 1 − s (largest difference {mirror:.1e} off the"
        " centre vertex, where both fall back to the same rim point). Both put r near"
        " (0, 0, −1), where m → 0: every coordinate lies within"
        f" {rim:.4f} of the map's rim. The grid and the camera are symmetric about x = 0, so"
        " the error of one frame is the other's mirrored and the figures agree to rounding."
        " What these rows measure is the coordinate the frame samples at the singularity"
        " (finite: no NaN, no hole) and, per vertex, the jump between rim points that the"
        " vertex stage interpolates across. What differs between the meshes is validity,"
        " which the columns do not show: the float64 export marks"
        f" {int((~valid_a).sum())} of {n} vertices invalid for the m = 0 grid (where m < ε_m)"
        f" and {int((~valid_b).sum())} of {n} for the zero-normal grid (a zero normal is"
        " never valid), while the frame still samples the finite coordinate. Mesa's"
        " fixed-function side samples nothing on the zero-normal grid (GL_NORMALIZE divides"
        " a zero normal by its zero length): every pixel of it is a hole.",
        "",
    ]


def run_ff(inputs: dict[str, Any]) -> np.ndarray:
    with tempfile.TemporaryDirectory() as tmp:
        case_path, frame_path = Path(tmp) / "case.npz", Path(tmp) / "frame.npy"
        np.savez(case_path, **inputs)
        script = Path(__file__).with_name("stability_ff.py")
        r = subprocess.run(
            [sys.executable, str(script), str(case_path), str(frame_path)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        if r.returncode != 0:
            raise RuntimeError(r.stderr[-2000:])
        return np.load(frame_path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--out", type=Path, default=Path("docs"))
    args = ap.parse_args()
    rows = []
    all_cases = cases(args.size)
    for case in all_cases:
        scene = parse_scene(case["doc"])
        env = load_inputs(scene).env
        truth, ids, _ = reference_coords(scene, env, scene.times()[0], 0)
        periodic = case["mode"]
        ff = run_ff(ff_inputs(case, args.size)).astype(np.float64)
        got = [("fixed-function (Mesa)", metrics(ff, truth, ids, periodic))]
        for stage in STAGES:
            with tempfile.TemporaryDirectory() as tmp:
                render_scene(parse_scene(staged(case["doc"], stage)), Path(tmp))
                ours = read_image(Path(tmp) / "frame_0000.exr").astype(np.float64)
            got.append((f"Texgen, {stage} stage", metrics(ours, truth, ids, periodic)))
        rows.append((case["name"], got))
        print(case["name"], got, file=sys.stderr)
    # NaN in the input: Texgen refuses it; the fixed-function pipeline draws it
    nan_case = all_cases[4]
    doc = dict(nan_case["doc"])
    mesh = dict(doc["mesh"])
    pos = np.array(mesh["positions"], dtype=np.float64)
    pos[12, 0] = np.nan
    try:
        parse_scene({**doc, "mesh": {**mesh, "positions": pos.tolist()}})
        refused = "accepted (a bug)"
    except SceneError as exc:
        refused = f"refused: `{exc.errors[0].pointer}`: {exc.errors[0].message}"
    nan_inputs = ff_inputs(nan_case, args.size)
    nan_inputs["positions"] = nan_inputs["positions"].copy()
    nan_inputs["positions"][12, 0] = np.nan
    nan_ff = run_ff(nan_inputs)
    nan_holes = int((nan_ff[..., 3] < 0.5).sum()) - int(
        (run_ff(ff_inputs(nan_case, args.size))[..., 3] < 0.5).sum()
    )

    def fmt(m: dict[str, Any]) -> str:
        err = "—" if m["compared"] == 0 else f"{m['err_p99']:.2f} / {m['err_max']:.2f}"
        where = f"{m['textured_where_invalid']} of {m['invalid']}" if m["invalid"] else "—"
        return f"{m['nonfinite']} | {m['holes']} | {where} | {err}"

    from renderer.gl.context import get_context, renderer_string

    lines = [
        "# Numerical stability: Mesa's fixed-function pipeline beside Texgen",
        "",
        f"Measured on {renderer_string(get_context())}, {os.cpu_count()} cores,"
        f" {dt.date.today().isoformat()}, {args.size}² frames. Reproduce:"
        f" `.venv/bin/python bench/stability.py --size {args.size}` (7 s here).",
        "",
        "Both draw the same geometry, with a ramp texture (red = s, green = t, alpha 1; the"
        " border and the background have alpha 0), nearest filtering, so each pixel's colour"
        " is the coordinate it sampled. The fixed-function side (bench/stability_ff.py) uses"
        " glTexGen (EYE_LINEAR with the texture matrix for the projector, SPHERE_MAP),"
        " GL_NORMALIZE and the texture matrix on the UVs, as an application of the article's"
        " time would; the texture matrix and the vertex data are float32 there, as GL stores"
        " them. The truth is the float64 reference (renderer/reference.py) at each pixel"
        " centre.",
        "",
        "Columns: **NaN/Inf px** in the float frame read back; **holes**: pixels of the"
        " surface where the texture should be but nothing was sampled (a NaN coordinate samples"
        " nothing); **textured where invalid**: pixels the texture was drawn on where it does"
        " not apply (q ≤ ε: behind the projector) out of all such pixels; **error p99 /"
        " max**: distance in texels of the 256² ramp between the sampled and the true"
        " coordinate (nearest filtering adds up to 0.7 by itself), where it applies and was"
        " drawn. Texgen is shown with texgen computed per vertex (the fixed-function way, the"
        " `balanced` default) and per fragment (`texgen_stage: fragment`).",
        "",
        "At the sphere map's singular configurations the per-vertex forms (fixed-function and"
        " Texgen's vertex stage alike) interpolate coordinates that jump between vertices, so"
        " their error against the per-pixel truth is large by construction; what differs is"
        " whether the result is defined (no NaN, no hole) — the fragment stage removes the"
        " error itself.",
        "",
        "| case | renderer | NaN/Inf px | holes | textured where invalid | error p99 / max |",
        "|---|---|---|---|---|---|",
    ]
    for name, got in rows:
        for k, (who, m) in enumerate(got):
            lines.append(f"| {name if k == 0 else ''} | {who} | {fmt(m)} |")
    lines += [
        f"| NaN in a vertex position | fixed-function (Mesa) | draws it: {max(nan_holes, 0)}"
        " pixels lost to the broken triangles | | | |",
        f"| | Texgen | {refused} | | | |",
        "",
        *mirrored_rows(all_cases[1], all_cases[2]),
        "What Texgen does in each case (DESIGN §8; tests/stability proves each with"
        " Hypothesis around the singularity):",
        "",
        "- **q ≤ 0, straddling triangles**: (s, t, r, q) are interpolated and divided per"
        " fragment, and the layer applies only where q > ε (and, with `backface`, where the"
        " surface faces the projector): no back-projection, no streaks where q crosses 0.",
        "- **r = (0, 0, −1)**: where m < ε the coordinate is the rim point towards r_xy"
        " (else n_xy, else (1, 0)) and the vertex is marked invalid: finite, on the map's rim.",
        "- **zero and non-unit normals**: normalised with a length threshold; a zero normal is"
        " invalid and its coordinate finite.",
        "- **singular and non-uniform model matrices**: the normal matrix is the cofactor"
        " matrix × sign(det), scaled to a largest entry of 1: defined for singular matrices"
        " (a flattened sphere keeps the disc's normal), and usable in float32 up to condition"
        " numbers ~1e12.",
        "- **huge times**: the texture matrix's translation is reduced modulo the address"
        " period in float64 before it reaches float32.",
        "- **far from the origin**: positions are centred in float64 before the float32 upload;"
        " the offset is folded into the float64 matrices.",
        "- **NaN/Inf in the input**: refused with the field's JSON pointer (HTTP 422).",
        "",
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "stability.md").write_text("\n".join(lines))
    print(f"wrote {args.out / 'stability.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
