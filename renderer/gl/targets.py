"""A job's render targets: the draw target (``supersample`` × the size, MSAA or not), its
resolve, and the frame read back."""

from __future__ import annotations

from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from renderer.gl import raw
from renderer.gl.programs import utility_program
from renderer.gl.uniforms import write_uniform


class Targets:
    """With supersampling the big image is a texture the downsample pass reads. Every object
    is created through ``own`` (the job's: it releases them)."""

    def __init__(
        self,
        ctx: moderngl.Context,
        size: tuple[int, int],
        samples: int,
        supersample: int,
        own: Any,
    ) -> None:
        self.ctx = ctx
        self.size = size
        self.supersample = k = supersample
        big = (size[0] * k, size[1] * k)
        big_tex = k > 1 and not samples
        if big_tex:
            color: Any = own(ctx.texture(big, 4, dtype="f4"))
        else:
            color = own(ctx.renderbuffer(big, 4, samples=samples, dtype="f4"))
        depth = own(ctx.depth_renderbuffer(big, samples=samples))
        self.fbo: moderngl.Framebuffer = own(ctx.framebuffer([color], depth))
        self.fbo.use()
        self.samples_used = raw.bound_samples() if samples else 0
        self.multisampled = bool(samples)
        self.big_tex: moderngl.Texture | None = color if big_tex else None
        self.big_resolve: moderngl.Framebuffer | None = None
        if samples and k > 1:
            self.big_tex = own(ctx.texture(big, 4, dtype="f4"))
            self.big_resolve = own(ctx.framebuffer([self.big_tex]))
        self.resolve: moderngl.Framebuffer = self.fbo
        if samples or k > 1:
            self.resolve = own(ctx.framebuffer([own(ctx.renderbuffer(size, 4, dtype="f4"))]))
        self.down: moderngl.Program | None = None
        self.down_vao: moderngl.VertexArray | None = None
        if self.big_tex is not None:
            self.big_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self.down = utility_program(ctx, "downsample")
            self.down_vao = own(ctx.vertex_array(self.down, []))

    def read(self) -> NDArray[np.float32]:
        """The last frame drawn into ``fbo``, resolved: linear RGBA float32, top row first."""
        if self.big_tex is not None:
            assert self.down is not None and self.down_vao is not None
            if self.big_resolve is not None:
                self.ctx.copy_framebuffer(self.big_resolve, self.fbo)
            self.resolve.use()
            self.ctx.disable(moderngl.DEPTH_TEST)
            self.big_tex.use(15)
            write_uniform(self.down, "u_src", 15)
            write_uniform(self.down, "u_k", self.supersample)
            self.down_vao.render(moderngl.TRIANGLES, vertices=3)
            raw.finish_without_gil()
        elif self.multisampled:
            self.ctx.copy_framebuffer(self.resolve, self.fbo)
            raw.finish_without_gil()  # the resolve runs on llvmpipe's threads: wait GIL-free
        w, h = self.size
        data = self.resolve.read(components=4, dtype="f4")
        return np.frombuffer(data, dtype=np.float32).reshape(h, w, 4)[::-1]
