"""A scene in, frames, coordinates and a report out: the renderer's one entry point."""

from __future__ import annotations

import json
import shutil
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from renderer import encode, export
from renderer.assets import AssetLookup, no_assets
from renderer.layers import Env, attributes_read, make_env
from renderer.meshes import Mesh, load_mesh
from renderer.textures import Texture, load_texture
from schemas import DEFAULT_LIMITS, Limits, Scene, SceneError
from schemas.errors import escape
from schemas.scene import (
    AssetTexture,
    BuiltinMesh,
    DataTexture,
    InlineMesh,
    MatrixLayer,
    SphereMapFrom,
)

Progress = Callable[[int, int], None]


class RenderCancelledError(Exception):
    """Raised by ``render_scene`` when its ``cancelled`` check turns true between frames."""


@dataclass
class Timings:
    ms: dict[str, float] = field(default_factory=dict)

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.ms[name] = self.ms.get(name, 0.0) + (time.perf_counter() - start) * 1e3


@dataclass(frozen=True)
class Inputs:
    """What a scene's layers need, loaded: the mesh and only the textures layers use."""

    mesh: Mesh
    textures: dict[str, Texture]
    env: Env


def check_uvs(scene: Scene, mesh: Mesh) -> None:
    """A layer that reads uvs needs a mesh that has them (known once a file is loaded)."""
    for i, layer in enumerate(scene.layers):
        if isinstance(layer, MatrixLayer) and layer.source == "uv" and mesh.uvs is None:
            raise SceneError.at("/mesh/uvs", f"layer {i} reads uvs but the mesh has none")


def load_inputs(
    scene: Scene, limits: Limits = DEFAULT_LIMITS, assets: AssetLookup = no_assets
) -> Inputs:
    mesh = load_mesh(scene.mesh, limits, assets)
    check_uvs(scene, mesh)
    used = {layer.texture for layer in scene.layers}
    textures = {
        name: load_texture(spec, f"/textures/{escape(name)}", limits, assets)
        for name, spec in scene.textures.items()
        if name in used
    }
    return Inputs(mesh, textures, make_env(scene, mesh, textures))


def check_inputs(
    scene: Scene, limits: Limits = DEFAULT_LIMITS, assets: AssetLookup = no_assets
) -> None:
    """Decode every byte a scene carries or names — a mesh file, each image, inline or an
    asset — and check what is known only then (the mesh has uvs a layer reads, an image's
    size), without rendering: the service does this before it accepts a job, so a request
    whose bytes are bad is answered 422, not accepted and failed later. Raises
    ``SceneError`` with the pointer of the bad bytes."""
    if not isinstance(scene.mesh, BuiltinMesh | InlineMesh):
        check_uvs(scene, load_mesh(scene.mesh, limits, assets))
    for name, spec in scene.textures.items():
        ptr = f"/textures/{escape(name)}"
        if isinstance(spec, SphereMapFrom):
            spec, ptr = spec.sphere_map_from, ptr + "/sphere_map_from"
        if isinstance(spec, DataTexture | AssetTexture):
            load_texture(spec, ptr, limits, assets)


def check_export(scene: Scene, vertices: int, limits: Limits) -> None:
    if scene.output.texcoords == "none":
        return
    size = export.export_bytes(
        vertices, list(scene.layers), len(scene.times()), scene.knobs().coords_precision
    )
    if size > limits.texcoords_bytes:
        raise SceneError.at(
            "/output/texcoords",
            f"the export would hold {size} bytes, over the limit of {limits.texcoords_bytes}",
        )


def write_texcoords(scene: Scene, inputs: Inputs, path: Path) -> list[export.LayerCoords]:
    times = scene.times()
    coords = export.compute(list(scene.layers), inputs.env, times, scene.knobs().coords_precision)
    if path.suffix == ".json":
        export.write_json(path, inputs.mesh.positions, times, coords)
    else:
        compress = scene.output.npz_compression
        export.write_npz(path, inputs.mesh.positions, times, coords, compress=compress)
    return coords


def texcoords_only(
    scene: Scene, path: Path, limits: Limits = DEFAULT_LIMITS, assets: AssetLookup = no_assets
) -> dict[str, Any]:
    """``texgen texcoords``: numpy only, no GL. The export format is ``path``'s suffix."""
    fmt = "json" if path.suffix == ".json" else "npz"
    scene = scene.model_copy(update={"output": scene.output.model_copy(update={"texcoords": fmt})})
    timings = Timings()
    with timings.phase("load"):
        inputs = load_inputs(scene, limits, assets)
    check_export(scene, len(inputs.mesh.positions), limits)
    with timings.phase("texcoords"):
        write_texcoords(scene, inputs, path)
    return {"vertices": len(inputs.mesh.positions), "timings_ms": timings.ms}


def frame_name(i: int, fmt: str) -> str:
    return f"frame_{i:04d}.{fmt}"


def render_scene(
    scene: Scene,
    out_dir: Path,
    *,
    limits: Limits = DEFAULT_LIMITS,
    progress: Progress | None = None,
    cancelled: Callable[[], bool] | None = None,
    png_compression: int = 6,
    encode_threads: int | None = None,
    assets: AssetLookup = no_assets,
) -> dict[str, Any]:
    """Render every frame of ``scene`` into ``out_dir``; write coordinates and report.json.

    Frames are encoded on ``encode_threads`` threads (default: the cores the GL leaves free,
    at least one; ``renderer.gl.context.encoder_threads``) while the next
    frame renders; OIIO releases the GIL while it compresses. ``progress(done, total)`` is called
    as frames are written; ``cancelled()`` is checked before each frame and raises
    ``RenderCancelledError``."""
    from renderer.gl.context import encoder_threads, get_context, renderer_string
    from renderer.gl.draw import JobGL
    from renderer.gl.programs import program_cache

    out_dir.mkdir(parents=True, exist_ok=True)
    timings = Timings()
    t_start = time.perf_counter()
    with timings.phase("load"):
        inputs = load_inputs(scene, limits, assets)
    check_export(scene, len(inputs.mesh.positions), limits)
    ctx = get_context()
    programs = program_cache(ctx)
    compiled0, hits0 = programs.compiled, programs.hits
    times = scene.times()
    knobs = scene.knobs()
    out = scene.output
    layers = list(scene.layers)
    unique = times if scene.animated() else times[:1]
    checked = accuracy_frames(len(unique)) if scene.report.accuracy else set()
    stride = accuracy_stride(out.width, out.height, scene.report.accuracy_samples)
    kept: dict[int, np.ndarray] = {}
    files: list[str] = []
    nonfinite = 0
    qa_mask = None
    job: JobGL | None = None
    try:
        with timings.phase("upload"):  # compilation is timed inside, and moved out below
            job = JobGL.for_scene(ctx, programs, scene, inputs.env)
        timings.ms["compile"] = job.compile_ms
        timings.ms["upload"] -= job.compile_ms
        threads = encode_threads or encoder_threads(ctx)
        with ThreadPoolExecutor(threads, thread_name_prefix="encode") as pool:
            pending: deque[Future[tuple[list[str], int, float]]] = deque()
            done = 0

            def collect(block: bool) -> None:
                nonlocal nonfinite, done
                while pending and (block or pending[0].done()):
                    if cancelled is not None and cancelled():
                        raise RenderCancelledError(f"cancelled after {done} frames")
                    written, bad, ms = pending.popleft().result()
                    files.extend(written)
                    nonfinite += bad
                    timings.ms["encode"] = timings.ms.get("encode", 0.0) + ms
                    done += 1
                    if progress:
                        progress(done, len(times))

            try:
                for k, t in enumerate(unique):
                    if cancelled is not None and cancelled():
                        raise RenderCancelledError(f"cancelled before frame {k}")
                    with timings.phase("render"):
                        job.draw(t)
                        job.finish()
                    with timings.phase("readback"):
                        frame = job.read()
                    if k in checked:
                        kept[k] = np.array(frame[::stride, ::stride], dtype=np.float64)
                    pending.append(
                        pool.submit(_encode_frame, out_dir, k, frame, scene, png_compression)
                    )
                    collect(block=len(pending) > 2 * threads)
                collect(block=True)
            finally:
                for f in pending:
                    f.cancel()
        if len(unique) < len(times):
            with timings.phase("encode"):
                for k in range(1, len(times)):
                    for fmt in out.formats:
                        shutil.copyfile(out_dir / frame_name(0, fmt), out_dir / frame_name(k, fmt))
                        files.append(frame_name(k, fmt))
            if progress:
                progress(len(times), len(times))
        with timings.phase("qa"):
            qa_mask = job.qa_mask(times[0])
        accuracy = None
        if kept:
            with timings.phase("accuracy"):
                accuracy = frame_accuracy(scene, inputs.env, unique, kept, stride, ctx)
        gl_error = ctx.error
        gl_name = renderer_string(ctx)
        samples = job.samples_used
        uploaded = list(job.uploaded)
        upload_bytes = job.upload_bytes
    finally:
        if job is not None:
            job.release()
    coords: list[export.LayerCoords] | None = None
    if out.texcoords != "none":
        with timings.phase("texcoords"):
            name = f"texcoords.{out.texcoords}"
            coords = write_texcoords(scene, inputs, out_dir / name)
            files.append(name)
    if coords is None:
        coords = export.compute(layers, inputs.env, times[:1], "f64")
    timings.ms["total"] = (time.perf_counter() - t_start) * 1e3
    report = {
        "gl_renderer": gl_name,
        "gl_error": gl_error,
        "frames": {
            "requested": len(times),
            "rendered": len(unique),
            "reused": len(times) - len(unique),
        },
        "timings_ms": {k: round(v, 3) for k, v in timings.ms.items()},
        "work": {
            "programs_compiled": programs.compiled - compiled0,
            "program_cache_hits": programs.hits - hits0,
            "attributes_uploaded": uploaded,
            "upload_bytes": upload_bytes,
            "frames_rendered": len(unique),
            "frames_reused": len(times) - len(unique),
            "msaa_samples": samples,
            "quality": knobs.model_dump(),
            "nonfinite_pixels": nonfinite,
            "textures_loaded": sorted(inputs.textures),
        },
        "layers": layer_qa(coords, qa_mask),
        "accuracy": accuracy,
        "mesh": {
            "vertices": len(inputs.mesh.positions),
            "triangles": len(inputs.mesh.indices),
            "normals_computed": inputs.mesh.normals_computed,
            "attributes_read": sorted(attributes_read(layers)),
        },
        "files": files,
    }
    (out_dir / "report.json").write_text(json.dumps(report, indent=2))
    return report


ACCURACY_FRAMES = 8
ACCURACY_SAMPLES = 1 << 20  # reference samples per checked frame: about a second on 2 cores


def accuracy_frames(n: int) -> set[int]:
    """Up to ACCURACY_FRAMES frame indices, evenly spread, first and last included."""
    if n <= ACCURACY_FRAMES:
        return set(range(n))
    return {round(i * (n - 1) / (ACCURACY_FRAMES - 1)) for i in range(ACCURACY_FRAMES)}


def accuracy_stride(width: int, height: int, samples: int = 4) -> int:
    """Every stride-th pixel each way keeps a frame's check under ACCURACY_SAMPLES reference
    samples (65536 pixels at the default 4 × 4 samples)."""
    stride = 1
    while (-(-width // stride)) * (-(-height // stride)) * samples * samples > ACCURACY_SAMPLES:
        stride += 1
    return stride


def frame_accuracy(
    scene: Scene,
    env: Env,
    times: list[float],
    frames: dict[int, np.ndarray],
    stride: int,
    ctx: Any,
) -> dict[str, Any]:
    """Each kept frame against the reference renderer on the same pixel subgrid."""
    from renderer.reference import psnr, render_reference

    start = time.perf_counter()
    samples = scene.report.accuracy_samples
    rows = []
    for k in sorted(frames):
        ref = render_reference(scene, env, times[k], ctx=ctx, samples=samples, stride=stride)
        diff = frames[k][..., :3] - ref.image[..., :3]
        rmse = float(np.sqrt((diff**2).mean()))
        rows.append(
            {
                "frame": k,
                "time": times[k],
                "rmse": round(rmse, 7),
                "psnr_db": round(psnr(rmse), 3) if rmse > 0 else None,
                "max_abs": round(float(np.abs(diff).max()), 7),
                "off_pct": round(float((np.abs(diff).max(axis=-1) > 1 / 255).mean() * 100), 3),
            }
        )
    first = next(iter(frames.values()))
    return {
        "frames": rows,
        "stride": stride,
        "samples_per_pixel": samples * samples,
        "pixels_compared": int(first.shape[0] * first.shape[1]),
        "ms": round((time.perf_counter() - start) * 1e3, 3),
    }


def layer_qa(coords: list[export.LayerCoords], mask: np.ndarray | None) -> list[dict[str, Any]]:
    """Per layer: % of covered pixels (frame 0) where the layer is valid, and masked vertices."""
    covered = int(((mask >> 31) & 1).sum()) if mask is not None else 0
    out = []
    for lc in coords:
        on = int(((mask >> lc.index) & 1).sum()) if mask is not None else 0
        out.append(
            {
                "index": lc.index,
                "effect": lc.effect,
                "coverage_pct": round(100.0 * on / covered, 3) if covered else 0.0,
                "masked_vertices": int((~lc.valid[0]).sum()),
                "vertices": int(lc.valid.shape[1]),
            }
        )
    return out


def _encode_frame(
    out_dir: Path, k: int, frame: np.ndarray, scene: Scene, png_compression: int
) -> tuple[list[str], int, float]:
    """Sanitize and write one frame: (files, non-finite pixels replaced, ms spent)."""
    start = time.perf_counter()
    frame, bad = encode.sanitize(frame)
    written = _write_frame(out_dir, k, frame, scene, png_compression)
    return written, bad, (time.perf_counter() - start) * 1e3


def _write_frame(
    out_dir: Path, k: int, frame: np.ndarray, scene: Scene, png_compression: int
) -> list[str]:
    names = []
    for fmt in scene.output.formats:
        path = out_dir / frame_name(k, fmt)
        if fmt == "png":
            encode.write_png(path, frame, bits=scene.output.png_bits, compression=png_compression)
        else:
            encode.write_exr(path, frame, pixel_type=scene.output.exr_type)
        names.append(path.name)
    return names
