"""Depth passes a layer asks for (``Effect.depth_view``): the mesh from another point of view
into a depth texture, sampled by the layer's fragment program.

A context keeps the depth maps it rendered (``depth_maps``) as it keeps programs: a later job
whose pass would write the same texture — the same mesh shape, clip matrix (model, projector
pose and frustum), resolution and slope bias — draws with it instead (DESIGN §29: an
interactive client moving the camera about a scene with an occluding projector). The cache is
bounded in bytes, least recently used out first; an evicted map's texture and framebuffer are
released, never one a live job holds (``DepthMaps.acquire`` pins it until the job lets go)."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np

from renderer.cache import LRU
from renderer.effects.base import DepthView
from renderer.gl.context import on_close
from renderer.gl.programs import utility_program
from renderer.gl.uniforms import write_uniform
from renderer.meshes import Mesh

GL_DEPTH_CLAMP = 0x864F
DEPTH_MAP_BYTES = 256 * 1024 * 1024  # 16 maps of 2048² (4 bytes a texel)
VERSION = b"depth-1"  # bump when the pass below draws differently: old keys are then never hit


@dataclass(frozen=True)
class DepthMap:
    """A rendered depth pass: the texture the layer samples and its framebuffer."""

    texture: moderngl.Texture
    framebuffer: moderngl.Framebuffer

    @property
    def nbytes(self) -> int:
        width, height = self.texture.size
        return int(width * height * 4)

    def release(self) -> None:
        self.framebuffer.release()
        self.texture.release()


def depth_key(view: DepthView, mesh: Mesh) -> str:
    """Everything the pass's output depends on: the mesh's positions and indices (the pass
    reads no other attribute), the float64 clip matrix (centred object → the projector's clip
    space: the model matrix, the mesh centre, the projector's pose and frustum), the map's
    resolution and the slope bias; the program, depth clamp and clear are fixed (``VERSION``)."""
    h = hashlib.sha256(VERSION)
    h.update(mesh.shape_digest.encode())
    h.update(np.ascontiguousarray(view.clip, dtype=np.float64).tobytes())
    h.update(f"{view.resolution}:{float(view.slope)!r}".encode())
    return h.hexdigest()


class DepthMaps:
    """One context's depth maps, kept between jobs; ``rendered`` and ``reused`` count the
    passes drawn and the maps handed out again."""

    def __init__(self, ctx: moderngl.Context, max_bytes: int = DEPTH_MAP_BYTES) -> None:
        self.ctx = ctx
        self.cache: LRU[DepthMap] = LRU(max_bytes, lambda m: m.nbytes, DepthMap.release)
        self.rendered = 0
        self.reused = 0

    def acquire(
        self, view: DepthView, mesh: Mesh, vertex_array: Callable[[moderngl.Program], Any]
    ) -> tuple[str, DepthMap]:
        """The map of ``view`` of ``mesh`` (drawn through ``vertex_array`` if no earlier job
        left it) and its key, pinned: hand the key to ``unpin`` when the job is done."""
        key = depth_key(view, mesh)
        depth_map, made = self.cache.acquire(
            key, lambda: render_depth(self.ctx, view, vertex_array)
        )
        if made:
            self.rendered += 1
        else:
            self.reused += 1
        return key, depth_map

    def unpin(self, key: str) -> None:
        self.cache.unpin(key)

    def release(self) -> None:
        """Every map released (the context is going)."""
        self.cache.clear()


_maps: dict[int, DepthMaps] = {}


def depth_maps(ctx: moderngl.Context) -> DepthMaps:
    """The context's depth maps: one cache per process, like the context, kept across jobs
    and released when the context goes (``close_context``)."""
    maps = _maps.get(id(ctx))
    if maps is None or maps.ctx is not ctx:
        maps = _maps[id(ctx)] = DepthMaps(ctx)

        def close() -> None:
            if _maps.get(id(ctx)) is maps:
                del _maps[id(ctx)]
            maps.release()

        on_close(ctx, close)
    return maps


def render_depth(
    ctx: moderngl.Context, view: DepthView, vertex_array: Callable[[moderngl.Program], Any]
) -> DepthMap:
    """A ``view.resolution``² float depth texture of the mesh seen through ``view.clip``
    (nearest filtering, clamped, no comparison mode: the program compares and filters)."""
    program = utility_program(ctx, "depth")
    size = (view.resolution, view.resolution)
    tex: moderngl.Texture = ctx.depth_texture(size)
    try:
        fbo = ctx.framebuffer(depth_attachment=tex)
    except BaseException:
        tex.release()
        raise
    depth_map = DepthMap(tex, fbo)
    try:
        tex.compare_func = ""
        tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        tex.repeat_x = tex.repeat_y = False
        vao = vertex_array(program)
        write_uniform(program, "u_mvp", np.asarray(view.clip))
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        fbo.clear(depth=1.0)
        ctx.polygon_offset = (float(view.slope), 0.0)
        # depth clamp: geometry between the eye and the near plane is not clipped but written
        # at depth 0, so it occludes what lies behind it, as the export's ray cast says
        # (DESIGN §13)
        ctx.enable_direct(GL_DEPTH_CLAMP)
        try:
            vao.render(moderngl.TRIANGLES)
        finally:
            ctx.disable_direct(GL_DEPTH_CLAMP)
            ctx.polygon_offset = (0.0, 0.0)
    except BaseException:
        depth_map.release()
        raise
    return depth_map
