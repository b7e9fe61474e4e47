"""The one thing the reference renderer takes from GL: which triangle is visible at each
sample point (a visibility buffer of triangle ids, depth-tested, single-sample)."""

from __future__ import annotations

import moderngl
import numpy as np
from numpy.typing import NDArray

from renderer.env import Env
from renderer.gl.programs import utility_program
from renderer.gl.uniforms import write_uniform


def triangle_ids(ctx: moderngl.Context, env: Env, width: int, height: int) -> NDArray[np.int64]:
    """(height, width) triangle index per pixel centre, −1 where none; row 0 = the bottom."""
    program = utility_program(ctx, "visibility")
    objects: list[object] = []
    try:
        vbo = ctx.buffer(env.centred.astype("f4").tobytes())
        ibo = ctx.buffer(env.mesh.indices.astype("i4").tobytes())
        objects += [vbo, ibo]
        vao = ctx.vertex_array(
            program, [(vbo, "3f", "in_position")], index_buffer=ibo, index_element_size=4
        )
        objects.append(vao)
        ids = ctx.renderbuffer((width, height), 1, dtype="u4")
        depth = ctx.depth_renderbuffer((width, height))
        objects += [ids, depth]
        fbo = ctx.framebuffer([ids], depth)
        objects.append(fbo)
        write_uniform(program, "u_mvp", env.mvp)
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        fbo.clear(color=(0, 0, 0, 0), depth=1.0)
        vao.render(moderngl.TRIANGLES)
        raw = fbo.read(components=1, dtype="u4")
        out = np.frombuffer(raw, dtype=np.uint32).reshape(height, width).astype(np.int64)
        return out - 1
    finally:
        from renderer.gl.context import idle_framebuffer

        idle_framebuffer(ctx).use()
        for obj in reversed(objects):
            obj.release()  # type: ignore[attr-defined]
