"""report.json: timings, work counters, GL facts, per-layer QA and, when asked, each checked
frame's error against the reference renderer (DESIGN §4b)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from renderer import export
from renderer.effects.registry import attributes_read
from renderer.env import Env
from renderer.inputs import Inputs
from renderer.pipeline import Frames, Timings
from schemas.expect import renderer_key
from schemas.scene import Scene

ACCURACY_FRAMES = 8
ACCURACY_SAMPLES = 1 << 20  # reference samples per checked frame: about a second on 2 cores


@dataclass(frozen=True)
class GLFacts:
    """What the GL side of a job did."""

    renderer: str
    error: str
    msaa_samples: int
    attributes_uploaded: list[str]
    upload_bytes: int
    programs_compiled: int
    program_cache_hits: int
    visibility_passes: int = 0  # frame coherence (DESIGN §21): visibility buffers rasterised
    frames_reshaded: int = 0  # and frames shaded from one
    depth_passes: int = 0  # projector depth maps rendered (the frames' and the bakes')
    depth_maps_reused: int = 0  # and taken from the context's cache (renderer.gl.depth)
    coherence_fallback: str | None = None  # why the re-shade gave way to the forward path


def build(
    scene: Scene,
    inputs: Inputs,
    gl: GLFacts,
    frames: Frames,
    rendered: int,
    timings: Timings,
    layers: list[dict[str, Any]],
    accuracy: dict[str, Any] | None,
) -> dict[str, Any]:
    requested = len(scene.times())
    return {
        "gl_renderer": gl.renderer,
        "renderer_key": renderer_key(gl.renderer),
        "gl_error": gl.error,
        "frames": {"requested": requested, "rendered": rendered, "reused": requested - rendered},
        "timings_ms": {k: round(v, 3) for k, v in timings.ms.items()},
        "work": {
            "programs_compiled": gl.programs_compiled,
            "program_cache_hits": gl.program_cache_hits,
            "attributes_uploaded": gl.attributes_uploaded,
            "upload_bytes": gl.upload_bytes,
            "frames_rendered": rendered,
            "frames_reused": requested - rendered,
            "visibility_passes": gl.visibility_passes,
            "frames_reshaded": gl.frames_reshaded,
            "depth_passes": gl.depth_passes,
            "depth_maps_reused": gl.depth_maps_reused,
            "coherence_fallback": gl.coherence_fallback,
            "msaa_samples": gl.msaa_samples,
            "quality": scene.knobs().model_dump(),
            "nonfinite_pixels": frames.nonfinite,
            "textures_loaded": sorted(inputs.textures),
        },
        "layers": layers,
        "accuracy": accuracy,
        "mesh": {
            "vertices": len(inputs.mesh.positions),
            "triangles": len(inputs.mesh.indices),
            "normals_computed": inputs.mesh.normals_computed,
            "attributes_read": sorted(attributes_read(scene.layers)),
        },
        "files": frames.files,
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
    env_at: Callable[[int], Env],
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
        env = env_at(k)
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
