"""Frame coherence (DESIGN §21, §29): a static view's frames re-shaded from a visibility buffer.

Once per job (on the first frame): the mesh rasterised into a triangle id per sample (the
forward path's depth test, draw order and sample count, so the same triangle wins every
sample), then a classify pass (``glsl/classify.frag.glsl``) that lists, per pixel, the
triangles visible at its samples with the number each holds, stores every entry's
perspective-correct barycentrics at the pixel centre and at its 2×2 quad's other pixel
centres, and writes a depth that tells background pixels (1) from covered ones (0.5).

Each frame: a corner pass (``glsl/corners.frag.glsl``) computes the varyings of every
triangle corner, what the forward vertex program passes on (texgen where it runs per
vertex); then one full-screen pass (``glsl/reshade.frag.glsl``), depth-tested so that it
skips the background, shades each pixel's own entries at the pixel centre from their
corners' varyings, interpolated, each weighted by its count: the resolve, done. The mesh,
the entries and the varyings are textures.

Derivatives: the forward path's texture LOD and ``dFdx``/``dFdy`` are differences across a
2×2 quad of one triangle, its helper lanes extrapolating it. Here a quad's lanes shade
different triangles, so every effect samples and differentiates through one wrapper
(``glsl/sampling.glsl``): the re-shade runs each layer first at the quad's other pixels on
the pixel's own triangle (the stored barycentrics) and samples with ``textureGrad`` from the
same differences the forward quad would take: the same LOD, the effects' GLSL unchanged.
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

ENTRY_UNIT = 16  # texture unit of the per-pixel entries (layers and depth maps use 0…15)
CORNER_UNIT = 18  # and of the per-corner mesh: position, normal, uv
PACK_UNIT = 21  # and of each frame's varyings per triangle
ID_UNIT = 29  # and of the triangle ids, read by the classify pass
GL_VERSION_NEEDED = 420  # image load/store
MAX_BYTES = 1 << 29  # a job's per-pixel entries (1024², 4× MSAA: 128 MiB; beyond: forward)
MAX_TRIANGLES = (1 << 24) - 1  # an entry holds triangle + 1 in 24 bits


def entries_for(samples: int) -> int:
    """Entries a pixel's list may hold: a triangle per sample (0: one sample)."""
    return max(samples, 1)


def texels_per_pixel(samples: int) -> int:
    """RGBA 32-bit texels a pixel takes: two an entry (``glsl/classify.frag.glsl``)."""
    return 2 * entries_for(samples)


def supported(ctx: moderngl.Context, size: tuple[int, int], samples: int, triangles: int) -> bool:
    """Whether this GL can re-shade ``triangles`` at ``size`` (the drawn size,
    supersampling included) with ``samples``: image stores (the classify and corner
    passes), the texture units, and the per-pixel entries within the largest texture and
    ``MAX_BYTES``."""
    info = ctx.info
    units = int(info.get("GL_MAX_TEXTURE_IMAGE_UNITS", 16))
    side = int(info.get("GL_MAX_TEXTURE_SIZE", 8192))
    w, h = size
    fits = max(2 * w, h * entries_for(samples)) <= side
    fits = fits and w * h * 16 * texels_per_pixel(samples) <= MAX_BYTES
    fits = fits and triangles <= MAX_TRIANGLES
    return ctx.version_code >= GL_VERSION_NEEDED and units > ID_UNIT and fits


class Coherence:
    """A job's visibility buffer and re-shade programs; every GL object made through
    ``own`` (the job's: it releases them). ``lod_free``: the layers whose sampler ignores
    the LOD (``Signature.lod_free``)."""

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
        lod_free: frozenset[int] = frozenset(),
    ) -> None:
        self.ctx = ctx
        self.own = own
        self.vertex_array = vertex_array
        self.samples = samples
        self.lod_free = lod_free
        self.entries = entries_for(samples)
        self.big = (size[0] * supersample, size[1] * supersample)
        # each frame: the varyings per triangle, then every pixel's entries
        self.corner_program = programs.get(sig.reshading("corners"))
        self.program = programs.get(sig.reshading(lod_free=lod_free))
        self.shading = [self.program]
        self.programs = [self.corner_program, self.program]
        self.packs = sig.packed_texels()
        self.targets = Targets(ctx, size, 0, supersample, own)
        self.quads = [own(ctx.vertex_array(p, [])) for p in self.programs]
        self.pack_fbo: moderngl.Framebuffer | None = None  # a fragment a triangle
        self.pack_tex: moderngl.Texture | None = None
        self.corners: list[tuple[moderngl.Texture, int]] = []
        self.entries_tex: moderngl.Texture | None = None
        self.ready = False
        self.background = background
        self.visibility_passes = 0
        self.frames_reshaded = 0
        p = self.program
        write_uniform(p, "u_packed", PACK_UNIT)
        write_uniform(self.corner_program, "u_packed", 2)
        write_uniform(p, "u_background", np.array(background))
        write_uniform(p, "u_sample_weight", 1.0 / max(samples, 1))
        write_uniform(p, "u_entries", ENTRY_UNIT)
        write_uniform(p, "u_most", self.entries)
        write_uniform(p, "u_height", self.big[1])

    @staticmethod
    def reads_mvp(program: moderngl.Program) -> bool:
        """Whether a pass reads the MVP (none of the shading passes: the classify pass
        computed their barycentrics)."""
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
            # (positions: the classify pass's; the corner pass reads them where a layer does)
            write_uniform(self.corner_program, f"u_corner_{name}", CORNER_UNIT + unit)
            sent += data.nbytes
        triangles = len(indices)
        write_uniform(self.corner_program, "u_triangles", triangles)
        packed = -(-triangles * self.packs // CORNER_WIDTH)
        self.pack_tex = self.own(self.ctx.texture((CORNER_WIDTH, packed), 4, dtype="f4"))
        self.pack_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        # the corner pass writes its image; this only gives it a fragment a triangle
        where = (CORNER_WIDTH, -(-triangles // CORNER_WIDTH))
        self.pack_fbo = self.own(self.ctx.framebuffer([self.own(self.ctx.renderbuffer(where, 1))]))
        return sent

    def invalidate(self) -> None:
        """The view changed: rasterise the visibility buffer again before the next frame."""
        self.ready = False

    def visibility_pass(self, mvp: NDArray[np.float64]) -> None:
        """Triangle ids per sample, then the per-pixel entries, bound for the re-shade."""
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
            ctx, "classify", vertex="downsample", samples=self.entries, corner_width=CORNER_WIDTH
        )  # fmt: skip
        write_uniform(classify, "u_mvp", mvp)
        write_uniform(classify, "u_ndc_scale", 2.0 / np.array(big, dtype=np.float64))
        write_uniform(classify, "u_corner_position", CORNER_UNIT)
        for tex, unit in self.corners:
            tex.use(unit)
        entries = own(ctx.texture((2 * big[0], big[1] * self.entries), 4, dtype="u4"))
        entries.filter = (moderngl.NEAREST, moderngl.NEAREST)
        entries.bind_to_image(0, read=False, write=True)
        write_uniform(classify, "u_entries", 0)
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
        # the background, once: a frame writes every covered pixel and never a background
        # one (the classify pass left the colour undefined)
        fbo.clear(*self.background)
        ctx.memory_barrier()
        self.entries_tex = entries
        self.ready = True
        self.visibility_passes += 1

    def draw(self, mvp: NDArray[np.float64]) -> None:
        """One frame (its texgen uniforms already written into ``programs``)."""
        if not self.ready:
            self.visibility_pass(mvp)
        for tex, unit in self.corners:
            tex.use(unit)
        assert self.pack_fbo is not None and self.pack_tex is not None
        self.pack_fbo.use()
        self.ctx.disable(moderngl.DEPTH_TEST)
        self.pack_tex.bind_to_image(2, read=False, write=True)
        self.quads[0].render(moderngl.TRIANGLES, vertices=3)  # the varyings per triangle
        self.ctx.memory_barrier()
        self.pack_tex.use(PACK_UNIT)
        assert self.entries_tex is not None
        self.entries_tex.use(ENTRY_UNIT)
        fbo, ctx = self.targets.fbo, self.ctx
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = ">"  # the triangle lies in front of the covered pixels
        self.quads[1].render(moderngl.TRIANGLES, vertices=3)
        ctx.depth_func = "<"
        self.frames_reshaded += 1
