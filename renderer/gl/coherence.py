"""Frame coherence (DESIGN §21): a static view's frames re-shaded from a visibility buffer.

Once per job (on the first frame): the mesh rasterised into a triangle id per sample (the
forward path's depth test, draw order and sample count, so the same triangle wins every
sample), then a classify pass (``glsl/classify.frag.glsl``) that lists, per pixel, the
triangles visible at any sample of its 2×2 quad with the number of its own samples each
holds, stores the perspective-correct barycentrics of the pixel centre on the first four,
and writes a depth that tells quads of background alone (1), of at most four triangles
(0.5) and of more (0).

Each frame: a corner pass (``glsl/corners.frag.glsl``) computes the varyings of every
triangle corner, what the forward vertex program passes on (texgen where it runs per
vertex); then full-screen shading passes (``glsl/reshade.frag.glsl``), depth-tested so that
they run on whole quads only: the first shades a pixel's first four entries, the second
(MSAA only, blended on) the rest of the quads that hold more. Each entry is shaded at the
pixel centre from its corners' varyings, interpolated, and weighted by its count: the
resolve, done. The mesh and the varyings are textures, never storage buffers: helper lanes
must read them, and llvmpipe masks a helper's buffer loads.

Why per quad: the forward path's texture LOD and ``dFdx``/``dFdy`` are differences across a
2×2 quad of one triangle, helper lanes extrapolating it. Shading each of a quad's triangles
in all four of its pixels reproduces exactly that, so the effects' GLSL (implicit-LOD
``texture()``, derivatives of their own values) runs unchanged and never mixes triangles.
Interior quads (one triangle) shade once per pixel; only quads on an edge shade more.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from renderer.gl.programs import CORNER_WIDTH, ProgramCache, Signature, utility_program
from renderer.gl.targets import Targets
from renderer.gl.uniforms import declares, write_uniform

LIST_UNIT = 16  # texture unit of the per-pixel lists (layers and depth maps use 0…15)
BARY_UNIT = 17  # of the first entries' barycentrics
CORNER_UNIT = 18  # and of the per-corner mesh: position, normal, uv
PACK_UNIT = 21  # and of each frame's varyings per corner (up to 8 textures)
ID_UNIT = 29  # and of the triangle ids, read by the classify pass
GL_VERSION_NEEDED = 420  # image load/store
MAX_BYTES = 1 << 29  # a job's lists and barycentrics (1024², 4× MSAA: 96 MiB; beyond: forward)


def lists_for(samples: int) -> int:
    """4-entry lists a pixel needs: a quad's 4 pixels × ``samples`` (0: one) triangles."""
    return max(samples, 1)


def supported(ctx: moderngl.Context, sig: Signature, size: tuple[int, int], samples: int) -> bool:
    """Whether this GL can re-shade these layers at ``size`` (the drawn size,
    supersampling included) with ``samples``: image stores (the classify pass), the texture
    units, an attachment per texel of a corner's varyings (at most 8), and the per-pixel
    lists within the largest texture and ``MAX_BYTES``."""
    info = ctx.info
    units = int(info.get("GL_MAX_TEXTURE_IMAGE_UNITS", 16))
    packs = max((slot.texel for slot in sig.packing()), default=-1) + 1
    buffers = min(int(info.get("GL_MAX_DRAW_BUFFERS", 8)), 8)
    lists = lists_for(samples)
    side = int(info.get("GL_MAX_TEXTURE_SIZE", 8192))
    w, h = size
    fits = max(w, h * lists, h * 2) <= side and w * h * 16 * (lists + 2) <= MAX_BYTES
    return ctx.version_code >= GL_VERSION_NEEDED and units > ID_UNIT and packs <= buffers and fits


class Coherence:
    """A job's visibility buffer and re-shade programs; every GL object made through
    ``own`` (the job's: it releases them)."""

    def __init__(
        self,
        ctx: moderngl.Context,
        programs: ProgramCache,
        sig: Signature,
        size: tuple[int, int],
        supersample: int,
        samples: int,
        background: tuple[float, float, float, float],
        vertex_array: Callable[[moderngl.Program], Any],
        own: Callable[[Any], Any],
    ) -> None:
        self.ctx = ctx
        self.own = own
        self.vertex_array = vertex_array
        self.samples = samples
        self.lists = lists_for(samples)
        self.big = (size[0] * supersample, size[1] * supersample)
        # each frame: the varyings per corner, then the first four entries of every pixel,
        # then the rest of those that have more
        self.corner_program = programs.get(sig.reshading(self.lists, "corners"))
        self.program = programs.get(sig.reshading(self.lists))
        self.rest = programs.get(sig.reshading(self.lists, "rest")) if self.lists > 1 else None
        self.shading = [self.program] + ([self.rest] if self.rest is not None else [])
        self.programs = [self.corner_program, *self.shading]
        self.packs = max((slot.texel for slot in sig.packing()), default=-1) + 1
        self.targets = Targets(ctx, size, 0, supersample, own)
        self.quads = [own(ctx.vertex_array(p, [])) for p in self.programs[:2]]
        self.rest_points: Any = None  # the rest pass's quads, a 2-pixel point each
        self.pack_fbo: moderngl.Framebuffer | None = None
        self.pack_tex: list[moderngl.Texture] = []
        self.corners: list[tuple[moderngl.Texture, int]] = []
        self.lists_tex: moderngl.Texture | None = None
        self.bary_tex: moderngl.Texture | None = None
        self.ready = False
        self.background = background
        self.visibility_passes = 0
        self.frames_reshaded = 0
        for k in range(self.packs):
            for p in self.shading:
                write_uniform(p, f"u_pack{k}", PACK_UNIT + k)
        for p in self.shading:
            write_uniform(p, "u_background", np.array(background))
            write_uniform(p, "u_sample_weight", 1.0 / max(samples, 1))
            write_uniform(p, "u_lists", LIST_UNIT)
            write_uniform(p, "u_first", 4)
            write_uniform(p, "u_height", self.big[1])
        write_uniform(self.program, "u_bary", BARY_UNIT)
        if self.rest is not None:
            write_uniform(self.rest, "u_ndc_scale", 2.0 / np.array(self.big, dtype=np.float64))

    @staticmethod
    def reads_mvp(program: moderngl.Program) -> bool:
        """Whether a pass reads the MVP: where it computes barycentrics (the "rest" pass)."""
        return declares(program, "u_mvp")

    def upload(self, indices: NDArray[Any], attributes: dict[str, NDArray[Any]]) -> int:
        """The mesh per triangle corner, one texture per attribute the re-shade reads
        (``position``, ``normal``, ``uv``: float32 (V, C)); the bytes uploaded."""
        corners = indices.reshape(-1)
        rows = -(-len(corners) // CORNER_WIDTH)
        sent = 0
        for unit, name in enumerate(("position", "normal", "uv")):
            values = attributes.get(name)
            if values is None:
                continue
            comps = values.shape[1]
            data = np.zeros((rows * CORNER_WIDTH, comps), dtype=np.float32)
            data[: len(corners)] = values[corners]
            tex = self.own(self.ctx.texture((CORNER_WIDTH, rows), comps, data, dtype="f4"))
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self.corners.append((tex, CORNER_UNIT + unit))
            uniform = f"u_corner_{name}"
            # positions are uploaded for the classify pass; the corner pass reads them only
            # where a layer does
            if name != "position" or declares(self.corner_program, uniform):
                write_uniform(self.corner_program, uniform, CORNER_UNIT + unit)
            if self.rest is not None and name == "position":  # its barycentrics
                write_uniform(self.rest, uniform, CORNER_UNIT + unit)
            sent += data.nbytes
        self.pack_tex = []
        for _ in range(self.packs):
            tex = self.own(self.ctx.texture((CORNER_WIDTH, rows), 4, dtype="f4"))
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self.pack_tex.append(tex)
        self.pack_fbo = self.own(self.ctx.framebuffer(self.pack_tex))
        return sent

    def invalidate(self) -> None:
        """The view changed: rasterise the visibility buffer again before the next frame."""
        self.ready = False

    def visibility_pass(self, mvp: NDArray[np.float64]) -> None:
        """Triangle ids per sample, then the per-pixel lists, bound for the re-shade."""
        ctx, own, big = self.ctx, self.own, self.big
        program = utility_program(ctx, "visibility")
        write_uniform(program, "u_mvp", mvp)
        vao = self.vertex_array(program)
        ids = own(ctx.texture(big, 1, dtype="u4", samples=self.samples))
        depth = own(ctx.depth_renderbuffer(big, samples=self.samples))
        fbo = own(ctx.framebuffer([ids], depth))
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        vao.render(moderngl.TRIANGLES)
        classify = utility_program(
            ctx, "classify", vertex="downsample", samples=max(self.samples, 1),
            lists=self.lists, corner_width=CORNER_WIDTH,
        )  # fmt: skip
        write_uniform(classify, "u_mvp", mvp)
        write_uniform(classify, "u_ndc_scale", 2.0 / np.array(big, dtype=np.float64))
        write_uniform(classify, "u_corner_position", CORNER_UNIT)
        bary = own(ctx.texture((big[0], big[1] * 2), 4, dtype="f4"))
        bary.filter = (moderngl.NEAREST, moderngl.NEAREST)
        bary.bind_to_image(1, read=False, write=True)
        write_uniform(classify, "u_bary", 1)
        for tex, unit in self.corners:
            tex.use(unit)
        lists = own(ctx.texture((big[0], big[1] * self.lists), 4, dtype="u4"))
        lists.filter = (moderngl.NEAREST, moderngl.NEAREST)
        lists.bind_to_image(0, read=False, write=True)
        write_uniform(classify, "u_lists", 0)
        if not self.samples:
            ids.filter = (moderngl.NEAREST, moderngl.NEAREST)
        ids.use(ID_UNIT)
        write_uniform(classify, "u_ids", ID_UNIT)
        fbo = self.targets.fbo  # the classify pass writes its images and this depth buffer
        fbo.use()
        fbo.depth_mask = True
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "1"  # always
        own(ctx.vertex_array(classify, [])).render(moderngl.TRIANGLES, vertices=3)
        ctx.depth_func = "<"
        fbo.depth_mask = False  # kept: the re-shade tests against it
        # the background, once: a frame writes every pixel of the quads it shades and never
        # one of a quad of background alone (the classify pass left the colour undefined)
        fbo.clear(*self.background)
        ctx.memory_barrier()
        if self.rest is not None:
            self._rest_points(fbo)
        self.lists_tex = lists
        self.bary_tex = bary
        self.ready = True
        self.visibility_passes += 1

    def _rest_points(self, fbo: moderngl.Framebuffer) -> None:
        """The quads of more than four triangles (depth 0), read back once, as points the
        rest pass draws 2 pixels wide at each quad's centre: it shades them alone (a
        full-screen pass would test every other quad too, ~10 ms at 1024² on llvmpipe)."""
        assert self.rest is not None
        w, h = self.big
        raw = fbo.read(components=1, attachment=-1, dtype="f4")
        depth = np.frombuffer(raw, np.float32).reshape(h, w)
        qy, qx = np.nonzero(depth[::2, ::2] == 0.0)
        if self.rest_points is not None:
            self.rest_points.release()
            self.rest_points = None
        if not len(qx):
            return
        ndc = np.stack([(4.0 * qx + 2.0) / w - 1.0, (4.0 * qy + 2.0) / h - 1.0], axis=-1)
        buf = self.own(self.ctx.buffer(ndc.astype("f4").tobytes()))
        self.rest_points = self.own(self.ctx.vertex_array(self.rest, [(buf, "2f", "in_quad")]))

    def draw(self, mvp: NDArray[np.float64]) -> None:
        """One frame (its texgen uniforms already written into ``programs``)."""
        if not self.ready:
            self.visibility_pass(mvp)
        for tex, unit in self.corners:
            tex.use(unit)
        assert self.pack_fbo is not None
        self.pack_fbo.use()
        self.ctx.disable(moderngl.DEPTH_TEST)
        self.quads[0].render(moderngl.TRIANGLES, vertices=3)  # the varyings per corner
        for k, tex in enumerate(self.pack_tex):
            tex.use(PACK_UNIT + k)
        assert self.lists_tex is not None and self.bary_tex is not None
        self.lists_tex.use(LIST_UNIT)
        self.bary_tex.use(BARY_UNIT)
        fbo, ctx = self.targets.fbo, self.ctx
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = ">"  # the triangle lies in front of the quads with a triangle
        self.quads[1].render(moderngl.TRIANGLES, vertices=3)
        ctx.depth_func = "<"
        if self.rest_points is not None:
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE  # (the equation: GL's default, add)
            ctx.point_size = 2.0
            self.rest_points.render(moderngl.POINTS)
            ctx.point_size = 1.0
            ctx.disable(moderngl.BLEND)
            ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA  # moderngl's
        self.frames_reshaded += 1
