"""A scene in, frames, coordinates and a report out: the renderer's one entry point.
``render_scene`` = inputs (``renderer.inputs``) → the frame pipeline (``renderer.pipeline``:
render, read back, encode) → coordinates (``renderer.export``) → report (``renderer.report``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from renderer import encode, export, report
from renderer.assets import AssetLookup, no_assets
from renderer.bake import Bakes, bake_layers
from renderer.inputs import Inputs, check_export, load_inputs
from renderer.pipeline import MASK, FramePipeline, Frames, Progress, RenderCancelledError, Timings
from schemas import DEFAULT_LIMITS, Limits, Scene
from schemas.output import GLB, SCENE_FORMATS, USD_FORMATS

__all__ = ["RenderCancelledError", "render_scene", "texcoords_only"]


def draws_frames(scene: Scene) -> bool:
    """Whether a job draws its frames: some output holds pixels (a frame or an animation
    format), or the accuracy report compares them. A scene that asks only for the scene
    (scene.glb, scene.usdz) and the coordinates draws none (frame 0's QA mask is still drawn
    for the report)."""
    return any(f not in SCENE_FORMATS for f in scene.output.formats) or scene.report.accuracy


def write_texcoords(scene: Scene, inputs: Inputs, path: Path) -> list[export.LayerCoords]:
    times = scene.times()
    env_at = inputs.env_at if scene.orbit() is not None else None
    precision = scene.knobs().coords_precision
    coords = export.compute(list(scene.layers), inputs.env, times, precision, env_at=env_at)
    mesh = inputs.mesh
    arrays: dict[str, Any] | None = None
    if mesh.uvs_generated:  # the exports carry the unwrapped mesh's uvs and triangles
        arrays = {"uvs": mesh.uvs, "indices": mesh.indices}
    if path.suffix == ".json":
        export.write_json(path, mesh.positions, times, coords, mesh=arrays)
    else:
        compress = scene.output.npz_compression
        export.write_npz(path, mesh.positions, times, coords, compress=compress, mesh=arrays)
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
    at least one; ``renderer.gl.context.encoder_threads``) while the next frame renders.
    ``progress(done, total)`` is called as frames are written; ``cancelled()`` is checked
    before each frame and raises ``RenderCancelledError``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    timings = Timings()
    t_start = time.perf_counter()
    with timings.phase("load"):
        inputs = load_inputs(scene, limits, assets)
    check_export(scene, len(inputs.mesh.positions), limits)
    times = scene.times()
    unique = times if scene.animated() else times[:1]
    if not draws_frames(scene):  # only the scene (and the coordinates): no frame is drawn
        unique = []
    frames, gl, qa_mask, accuracy, baked = _draw(
        scene, inputs, unique, out_dir, timings, progress, cancelled, png_compression,
        encode_threads,
    )  # fmt: skip
    coords: list[export.LayerCoords] | None = None
    if scene.output.texcoords != "none":
        with timings.phase("texcoords"):
            name = f"texcoords.{scene.output.texcoords}"
            coords = write_texcoords(scene, inputs, out_dir / name)
            frames.files.append(name)
    if coords is None:
        coords = export.compute(list(scene.layers), inputs.env, times[:1], "f64")
    if GLB in scene.output.formats:
        with timings.phase("glb"):
            bakes = baked.images if baked is not None else None
            export.write_glb(out_dir / export.GLB_FILE, scene, inputs, coords, bakes)
            frames.files.append(export.GLB_FILE)
    for fmt in USD_FORMATS:
        if fmt in scene.output.formats:
            with timings.phase(fmt):
                bakes = baked.images if baked is not None else None
                name = export.USD_FILES[fmt]
                export.write_usd(out_dir / name, scene, inputs, coords, bakes)
                frames.files.append(name)
    timings.ms["total"] = (time.perf_counter() - t_start) * 1e3
    layers = report.layer_qa(coords, qa_mask)
    doc = report.build(scene, inputs, gl, frames, len(unique), timings, layers, accuracy)
    if baked is not None:
        doc["bakes"] = baked.facts
    (out_dir / "report.json").write_text(json.dumps(doc, indent=2))
    return doc


def _qa(job: Any, scene: Scene, inputs: Inputs, out_dir: Path, frames: Frames) -> Any:
    """Frame 0's QA mask (and mask.png when the scene asks for it)."""
    job.use_env(inputs.env)
    qa_mask = job.qa_mask(scene.times()[0])
    if scene.report.mask:
        encode.write_mask_png(out_dir / MASK, qa_mask)
        frames.files.append(MASK)
    return qa_mask


def _draw(
    scene: Scene,
    inputs: Inputs,
    unique: list[float],
    out_dir: Path,
    timings: Timings,
    progress: Progress | None,
    cancelled: Callable[[], bool] | None,
    png_compression: int,
    encode_threads: int | None,
) -> tuple[Frames, report.GLFacts, Any, dict[str, Any] | None, Bakes | None]:
    """The GL part of a job: upload, the frame pipeline, the QA mask, the accuracy check and
    the bakes; every GL object released before it returns."""
    from renderer.coherence import frame_coherent
    from renderer.gl.context import encoder_threads, get_context, renderer_string
    from renderer.gl.depth import depth_maps
    from renderer.gl.draw import JobGL
    from renderer.gl.programs import program_cache

    ctx = get_context()
    _ = ctx.error  # glGetError: an error flag left by whatever ran before is not this job's
    programs = program_cache(ctx)
    compiled0, hits0 = programs.compiled, programs.hits
    maps = depth_maps(ctx)
    depth0, reused0 = maps.rendered, maps.reused
    out = scene.output
    job: JobGL | None = None
    try:
        with timings.phase("upload"):  # compilation is timed inside, and moved out below
            coherent = frame_coherent(scene.knobs(), scene.layers, inputs.env_at, unique)
            job = JobGL.for_scene(ctx, programs, scene, inputs.env, coherent=coherent)
        timings.ms["compile"] = job.compile_ms
        timings.ms["upload"] -= job.compile_ms
        stride = report.accuracy_stride(out.width, out.height, scene.report.accuracy_samples)
        pipeline = FramePipeline(
            job, scene, out_dir, timings,
            threads=encode_threads or encoder_threads(ctx),
            png_compression=png_compression, progress=progress, cancelled=cancelled,
            keep=report.accuracy_frames(len(unique)) if scene.report.accuracy else set(),
            stride=stride, env_at=inputs.env_at,
        )  # fmt: skip
        frames = pipeline.run(unique, len(scene.times()))
        with timings.phase("qa"):
            qa_mask = _qa(job, scene, inputs, out_dir, frames)
        accuracy = None
        if frames.kept:
            with timings.phase("accuracy"):
                accuracy = report.frame_accuracy(
                    scene, inputs.env_at, unique, frames.kept, stride, ctx
                )
        baked = None
        if out.bake:
            with timings.phase("bake"):
                keep = any(f in SCENE_FORMATS for f in out.formats)
                baked = bake_layers(
                    scene, inputs.env, out_dir, ctx, programs, keep=keep,
                    png_compression=png_compression,
                )  # fmt: skip
            frames.files.extend(baked.files)
        gl = report.GLFacts(
            renderer=renderer_string(ctx),
            error=ctx.error,
            msaa_samples=job.samples_used,
            attributes_uploaded=list(job.uploaded),
            upload_bytes=job.upload_bytes,
            programs_compiled=programs.compiled - compiled0,
            program_cache_hits=programs.hits - hits0,
            visibility_passes=job.visibility_passes,
            frames_reshaded=job.frames_reshaded,
            depth_passes=maps.rendered - depth0,
            depth_maps_reused=maps.reused - reused0,
            coherence_fallback=job.coherence_fallback,
        )
        return frames, gl, qa_mask, accuracy, baked
    finally:
        if job is not None:
            job.release()
