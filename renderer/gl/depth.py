"""Depth passes a layer asks for (``Effect.depth_view``): the mesh from another point of view
into a depth texture, once per job, sampled by the layer's fragment program."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import moderngl
import numpy as np

from renderer.effects.base import DepthView
from renderer.gl.programs import utility_program
from renderer.gl.uniforms import write_uniform

GL_DEPTH_CLAMP = 0x864F


def render_depth(
    ctx: moderngl.Context,
    view: DepthView,
    vertex_array: Callable[[moderngl.Program], Any],
    own: Callable[[Any], Any],
) -> moderngl.Texture:
    """A ``view.resolution``² float depth texture of the mesh seen through ``view.clip``
    (nearest filtering, clamped, no comparison mode: the program compares and filters)."""
    program = utility_program(ctx, "depth")
    size = (view.resolution, view.resolution)
    tex: moderngl.Texture = ctx.depth_texture(size)
    own(tex)
    tex.compare_func = ""
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    tex.repeat_x = tex.repeat_y = False
    fbo = ctx.framebuffer(depth_attachment=tex)
    own(fbo)
    vao = vertex_array(program)
    write_uniform(program, "u_mvp", np.asarray(view.clip))
    fbo.use()
    ctx.enable(moderngl.DEPTH_TEST)
    fbo.clear(depth=1.0)
    ctx.polygon_offset = (float(view.slope), 0.0)
    # depth clamp: geometry between the eye and the near plane is not clipped but written at
    # depth 0, so it occludes what lies behind it, as the export's ray cast says (DESIGN §13)
    ctx.enable_direct(GL_DEPTH_CLAMP)
    try:
        vao.render(moderngl.TRIANGLES)
    finally:
        ctx.disable_direct(GL_DEPTH_CLAMP)
        ctx.polygon_offset = (0.0, 0.0)
    return tex
