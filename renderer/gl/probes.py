"""Draws that look inside a job's program rather than making a frame: the per-pixel (s, t)
probe (accuracy runs), the QA mask (per-layer validity bits) and the transform-feedback
capture of the vertex stage (tests).

They take any job that has what ``ProbeJob`` names (``renderer.gl.draw.JobGL`` has): this
module sits below ``draw`` and never imports it back."""

from __future__ import annotations

from typing import Any, Protocol, TypeVar

import moderngl
import numpy as np
from numpy.typing import NDArray

from renderer.env import Env
from renderer.gl.programs import ProgramCache, Signature
from renderer.gl.targets import Targets

T = TypeVar("T")


class ProbeJob(Protocol):
    """What the probes use of a job."""

    ctx: moderngl.Context
    size: tuple[int, int]
    programs: ProgramCache
    sig: Signature
    env: Env
    targets: Targets
    qa_fbo: moderngl.Framebuffer | None

    def _own(self, obj: T) -> T: ...

    def vertex_array(self, program: moderngl.Program, *, indexed: bool = True) -> Any: ...

    def write_static(
        self,
        program: moderngl.Program,
        base_color: tuple[float, float, float, float],
        *,
        mvp: bool = True,
    ) -> None: ...

    def write_texgen(self, program: moderngl.Program, t: float) -> None: ...

    def draw(self, t: float, fbo: moderngl.Framebuffer | None = None) -> None: ...


def mask_target(job: ProbeJob, *extra: str) -> moderngl.Framebuffer:
    """Single-sample colour + mask (+ extra float RGBA) attachments with depth, job-owned."""
    ctx, size = job.ctx, job.size
    color = job._own(ctx.renderbuffer(size, 4, dtype="f4"))
    mask = job._own(ctx.renderbuffer(size, 1, dtype="u4"))
    more = [job._own(ctx.renderbuffer(size, 4, dtype="f4")) for _ in extra]
    depth = job._own(ctx.depth_renderbuffer(size))
    fbo: moderngl.Framebuffer = job._own(ctx.framebuffer([color, mask, *more], depth))
    return fbo


def probe(job: ProbeJob, t: float, index: int) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Layer ``index``'s (s, t) at each pixel centre (single-sample) and the triangle drawn
    there (−1: none); top row first. A program variant that also writes them."""
    program = job.programs.get(job.sig.probing(index))
    fbo = mask_target(job, "probe")
    vao = job.vertex_array(program)
    job.write_static(program, (1.0, 1.0, 1.0, 1.0))
    job.write_texgen(program, t)
    fbo.use()
    job.ctx.enable(moderngl.DEPTH_TEST)
    fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    vao.render(moderngl.TRIANGLES)
    w, h = job.size
    coords = np.frombuffer(fbo.read(components=4, dtype="f4", attachment=2), np.float32)
    bits = np.frombuffer(fbo.read(components=1, dtype="u4", attachment=1), np.uint32)
    covered = (bits.reshape(h, w) >> 31).astype(bool)
    st = coords.reshape(h, w, 4)
    ids = np.where(covered, np.rint(st[..., 2]).astype(np.int64), -1)
    return st[::-1, :, :2].copy(), ids[::-1].copy()


def qa_mask(job: ProbeJob, t: float) -> NDArray[np.uint32]:
    """Per-pixel validity bits of each layer (bit i) and coverage (bit 31), single-sample,
    top row first."""
    if job.qa_fbo is None:
        job.qa_fbo = mask_target(job)
    job.draw(t, job.qa_fbo)
    return mask_bits(job, job.qa_fbo)


def mask_bits(job: ProbeJob, fbo: moderngl.Framebuffer) -> NDArray[np.uint32]:
    """The mask attachment of a ``mask_target``, top row first."""
    w, h = job.size
    raw = fbo.read(components=1, dtype="u4", attachment=1)
    return np.frombuffer(raw, dtype=np.uint32).reshape(h, w)[::-1]


def capture(job: ProbeJob, t: float) -> dict[str, NDArray[np.float32]]:
    """The vertex stage's outputs per vertex, by transform feedback (for tests).

    The capture program has no fragment stage, so it has no sampling uniforms and no
    colour: only each layer's texgen uniforms are written (all must exist); ``u_mvp`` is
    left unset, as nothing here reads gl_Position."""
    program = job.programs.get(job.sig, capture=True)
    job.write_texgen(program, t)
    varyings = job.sig.varyings()
    floats = sum(width for _, width in varyings)
    n = len(job.env.mesh.positions)
    out_buf = job._own(job.ctx.buffer(reserve=n * floats * 4))
    vao = job.vertex_array(program, indexed=False)
    job.targets.fbo.use()  # a draw needs a complete framebuffer bound, even with nothing drawn
    vao.transform(out_buf, mode=moderngl.POINTS, vertices=n)
    data = np.frombuffer(out_buf.read(), dtype=np.float32).reshape(n, floats)
    result, col = {}, 0
    for name, width in varyings:
        result[name] = data[:, col : col + width].copy()
        col += width
    return result
