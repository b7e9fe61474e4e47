"""A layer drawn into the mesh's UV space (DESIGN §14): the job's program in its bake variant
(``Signature.baking``: each triangle at its uvs, texgen per texel), one draw, read back."""

from __future__ import annotations

import moderngl
import numpy as np
from numpy.typing import NDArray

from renderer.env import Env
from renderer.gl.draw import FrameSpec, JobGL
from renderer.gl.probes import mask_bits, mask_target
from renderer.gl.programs import ProgramCache
from schemas.layers import LayerBase
from schemas.quality import QualityKnobs


def bake_knobs(knobs: QualityKnobs) -> QualityKnobs:
    """The scene's knobs for a bake: texgen and the projective divide per texel (the bake
    samples the surface, so per-vertex interpolation would only add its error), one sample
    per texel (coverage is decided at texel centres and the gutters are filled after)."""
    return knobs.model_copy(
        update={"texgen_stage": "fragment", "projective_divide": "fragment", "msaa": 0,
                "supersample": 1}
    )  # fmt: skip


def draw_bake(
    ctx: moderngl.Context,
    programs: ProgramCache,
    layer: LayerBase,
    env: Env,
    size: tuple[int, int],
    knobs: QualityKnobs,
    t: float,
) -> tuple[NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_], list[str]]:
    """(RGBA float32 (h, w, 4), top row = t 1: the layer's colour × strength where it
    applies and 0 elsewhere; which texels a triangle covers; where the layer applies; what
    was uploaded)."""
    w, h = size
    job = JobGL(ctx, programs, [layer], env, FrameSpec(w, h), bake_knobs(knobs), bake=True)
    try:
        fbo = mask_target(job)
        job.write_texgen(job.program, t)
        fbo.use()
        ctx.disable(moderngl.DEPTH_TEST)  # every triangle at z = 0: overlapping charts: last wins
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        job.vao.render(moderngl.TRIANGLES)
        job.finish()
        color = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)
        bits = mask_bits(job, fbo)
        covered, applies = (bits >> 31).astype(bool), (bits & 1).astype(bool)
        return color[::-1].copy(), covered, applies, list(job.uploaded)
    finally:
        job.release()
