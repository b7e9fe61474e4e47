"""One job's GL objects: buffers, textures, samplers, framebuffers; drawing and read-back.

Every object is created through ``JobGL._own`` and released in ``release`` (call it in
``finally``); the context and its program cache outlive the job.
"""

from __future__ import annotations

import time
from typing import Any, TypeVar

import moderngl
import numpy as np
from numpy.typing import NDArray

from renderer.gl import raw
from renderer.gl.context import idle_framebuffer
from renderer.gl.programs import ProgramCache, Signature, utility_program
from renderer.gl.raw import set_mirrored_repeat
from renderer.layers import Env, LayerSpec, effect_of, mvp
from renderer.textures import Texture
from schemas.scene import Scene

T = TypeVar("T")
F64 = NDArray[np.float64]

FILTERS = {
    "nearest": (moderngl.NEAREST, moderngl.NEAREST),
    "linear": (moderngl.LINEAR, moderngl.LINEAR),
    "trilinear": (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR),
}


def write_uniform(program: moderngl.Program, name: str, value: F64 | float | int) -> bool:
    """Set a uniform from a float64 value (matrices column-major); False if the compiler
    removed it."""
    member = program.get(name, None)
    if member is None:
        return False
    assert isinstance(member, moderngl.Uniform)
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 2:
        member.write(np.ascontiguousarray(arr.T, dtype=np.float32).tobytes())
    elif arr.ndim == 1:
        member.value = tuple(float(x) for x in arr)
    else:
        member.value = value
    return True


class JobGL:
    """Uploads what the scene's layers read, then draws frames into a float target."""

    def __init__(
        self,
        ctx: moderngl.Context,
        programs: ProgramCache,
        layers: list[LayerSpec],
        env: Env,
        *,
        width: int,
        height: int,
        msaa: int,
        background: tuple[float, float, float, float],
        base_color: tuple[float, float, float, float],
        stage: str = "vertex",
        divide: str = "fragment",
        supersample: int = 1,
        filter_override: str = "layer",
        anisotropy: int | None = None,
    ) -> None:
        self.ctx = ctx
        self.layers = layers
        self.env = env
        self.size = (width, height)
        self.background = background
        self.objects: list[Any] = []
        self.uploaded: list[str] = []
        self.upload_bytes = 0
        self.sig = Signature.of(layers, stage=stage, divide=divide)
        self.supersample = supersample
        self.filter_override = filter_override
        self.anisotropy = anisotropy
        self.programs = programs
        start = time.perf_counter()
        self.program = programs.get(self.sig)
        self.compile_ms = (time.perf_counter() - start) * 1e3
        self.samples = min(msaa, ctx.max_samples) if msaa > 1 else 0
        try:
            self._upload()
            self._make_targets()
            write_uniform(self.program, "u_base", np.array(base_color))
            write_uniform(self.program, "u_mvp", mvp(env))
        except BaseException:
            self.release()
            raise

    @classmethod
    def for_scene(
        cls, ctx: moderngl.Context, programs: ProgramCache, scene: Scene, env: Env
    ) -> JobGL:
        """The job for a scene: its layers, output size and background, base colour and every
        quality knob."""
        out, k = scene.output, scene.knobs()
        return cls(
            ctx,
            programs,
            list(scene.layers),
            env,
            width=out.width,
            height=out.height,
            msaa=k.msaa,
            background=out.background,
            base_color=scene.base_color,
            stage=k.texgen_stage,
            divide=k.projective_divide,
            supersample=k.supersample,
            filter_override=k.filter,
            anisotropy=k.anisotropy,
        )

    def _own(self, obj: T) -> T:
        self.objects.append(obj)
        return obj

    # -- uploads --------------------------------------------------------------------------

    def _buffer(self, name: str, data: NDArray[Any]) -> moderngl.Buffer:
        raw = np.ascontiguousarray(data).tobytes()
        self.upload_bytes += len(raw)
        self.uploaded.append(name)
        return self._own(self.ctx.buffer(raw))

    def _upload(self) -> None:
        mesh = self.env.mesh
        ctx = self.ctx
        attrs = self.sig.attributes
        content = [(self._buffer("position", self.env.centred.astype("f4")), "3f", "in_position")]
        if "normal" in attrs:
            content.append((self._buffer("normal", mesh.normals.astype("f4")), "3f", "in_normal"))
        if "uv" in attrs:
            assert mesh.uvs is not None
            content.append((self._buffer("uv", mesh.uvs.astype("f4")), "2f", "in_uv"))
        self.ibo = self._own(ctx.buffer(mesh.indices.astype("i4").tobytes()))
        self.upload_bytes += mesh.indices.nbytes
        self.content = content
        self.vao = self._own(
            ctx.vertex_array(self.program, content, index_buffer=self.ibo, index_element_size=4)
        )
        self.textures: dict[str, moderngl.Texture] = {}
        for i, layer in enumerate(self.layers):
            filt = layer.filter if self.filter_override == "layer" else self.filter_override
            gl_tex = self._texture(
                layer.texture, self.env.textures[layer.texture], mip=filt == "trilinear"
            )
            sampler = self._own(ctx.sampler(texture=gl_tex))
            sampler.filter = FILTERS[filt]
            aniso = self.anisotropy or layer.anisotropy
            sampler.anisotropy = float(min(aniso, ctx.max_anisotropy))
            if layer.address == "border":
                sampler.border_color = layer.border_color
            elif layer.address == "edge":
                sampler.repeat_x = sampler.repeat_y = False
            elif layer.address == "mirror":
                set_mirrored_repeat(int(sampler._glo))  # type: ignore[attr-defined]
            sampler.use(i)
            gl_tex.use(i)
            write_uniform(self.program, f"u_tex{i}", i)
            write_uniform(self.program, f"u_strength{i}", layer.strength)

    def _texture(self, name: str, tex: Texture, *, mip: bool) -> moderngl.Texture:
        gl_tex = self.textures.get(name)
        if gl_tex is None:
            raw = tex.pixels.astype(np.float16).tobytes()
            gl_tex = self._own(self.ctx.texture((tex.width, tex.height), 4, raw, dtype="f2"))
            self.upload_bytes += len(raw)
            self.textures[name] = gl_tex
        if mip and gl_tex.extra != "mip":
            gl_tex.build_mipmaps()
            gl_tex.extra = "mip"
        return gl_tex

    # -- targets --------------------------------------------------------------------------

    def _make_targets(self) -> None:
        """Draw target (``supersample`` × the size, MSAA or not), its resolve, and the final
        frame. With supersampling the big image is a texture the downsample pass reads."""
        ctx, size = self.ctx, self.size
        k = self.supersample
        big = (size[0] * k, size[1] * k)
        if k > 1 and not self.samples:
            color: Any = self._own(ctx.texture(big, 4, dtype="f4"))
        else:
            color = self._own(ctx.renderbuffer(big, 4, samples=self.samples, dtype="f4"))
        depth = self._own(ctx.depth_renderbuffer(big, samples=self.samples))
        self.fbo = self._own(ctx.framebuffer([color], depth))
        self.fbo.use()
        self.samples_used = raw.bound_samples() if self.samples else 0
        self._big_tex: moderngl.Texture | None = color if k > 1 and not self.samples else None
        self._big_resolve: moderngl.Framebuffer | None = None
        if self.samples and k > 1:
            self._big_tex = self._own(ctx.texture(big, 4, dtype="f4"))
            self._big_resolve = self._own(ctx.framebuffer([self._big_tex]))
        if self.samples or k > 1:
            resolved = self._own(ctx.renderbuffer(size, 4, dtype="f4"))
            self.resolve = self._own(ctx.framebuffer([resolved]))
        else:
            self.resolve = self.fbo
        if self._big_tex is not None:
            self._big_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._down = utility_program(ctx, "downsample")
            self._down_vao = self._own(ctx.vertex_array(self._down, []))
        self._qa_fbo: moderngl.Framebuffer | None = None

    # -- frames ---------------------------------------------------------------------------

    def _set_layer_uniforms(self, program: moderngl.Program, t: float) -> None:
        for i, layer in enumerate(self.layers):
            for name, value in effect_of(layer).uniforms(layer, self.env, t).items():
                write_uniform(program, f"{name}{i}", value)

    def set_time(self, t: float) -> None:
        self._set_layer_uniforms(self.program, t)

    def draw(self, t: float, fbo: moderngl.Framebuffer | None = None) -> None:
        self.set_time(t)
        target = fbo or self.fbo
        target.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        target.clear(*self.background, depth=1.0)
        self.vao.render(moderngl.TRIANGLES)

    def finish(self) -> None:
        raw.finish_without_gil()

    def read(self) -> NDArray[np.float32]:
        """The last frame, linear RGBA float32, top row first."""
        if self._big_tex is not None:
            if self._big_resolve is not None:
                self.ctx.copy_framebuffer(self._big_resolve, self.fbo)
            self.resolve.use()
            self.ctx.disable(moderngl.DEPTH_TEST)
            self._big_tex.use(15)
            write_uniform(self._down, "u_src", 15)
            write_uniform(self._down, "u_k", self.supersample)
            self._down_vao.render(moderngl.TRIANGLES, vertices=3)
            raw.finish_without_gil()
        elif self.samples:
            self.ctx.copy_framebuffer(self.resolve, self.fbo)
            raw.finish_without_gil()  # the resolve runs on llvmpipe's threads: wait GIL-free
        w, h = self.size
        data = self.resolve.read(components=4, dtype="f4")
        return np.frombuffer(data, dtype=np.float32).reshape(h, w, 4)[::-1]

    def probe(self, t: float, index: int) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        """Layer ``index``'s (s, t) at each pixel centre (single-sample) and the triangle drawn
        there (−1: none); top row first. For accuracy runs: a program variant that also
        writes them."""
        program = self.programs.get(self.sig.probing(index))
        size = self.size
        color = self._own(self.ctx.renderbuffer(size, 4, dtype="f4"))
        mask = self._own(self.ctx.renderbuffer(size, 1, dtype="u4"))
        st = self._own(self.ctx.renderbuffer(size, 4, dtype="f4"))
        depth = self._own(self.ctx.depth_renderbuffer(size))
        fbo = self._own(self.ctx.framebuffer([color, mask, st], depth))
        vao = self._own(
            self.ctx.vertex_array(
                program, self.content, index_buffer=self.ibo, index_element_size=4
            )
        )
        write_uniform(program, "u_base", np.array((1.0, 1.0, 1.0, 1.0)))
        write_uniform(program, "u_mvp", mvp(self.env))
        for i, layer in enumerate(self.layers):
            write_uniform(program, f"u_tex{i}", i)
            write_uniform(program, f"u_strength{i}", layer.strength)
        self._set_layer_uniforms(program, t)
        fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        vao.render(moderngl.TRIANGLES)
        w, h = size
        coords = np.frombuffer(fbo.read(components=4, dtype="f4", attachment=2), np.float32)
        bits = np.frombuffer(fbo.read(components=1, dtype="u4", attachment=1), np.uint32)
        covered = (bits.reshape(h, w) >> 31).astype(bool)
        probe = coords.reshape(h, w, 4)
        ids = np.where(covered, np.rint(probe[..., 2]).astype(np.int64), -1)
        return probe[::-1, :, :2].copy(), ids[::-1].copy()

    def qa_mask(self, t: float) -> NDArray[np.uint32]:
        """Per-pixel validity bits of each layer (bit i) and coverage (bit 31), single-sample,
        top row first."""
        if self._qa_fbo is None:
            size = self.size
            color = self._own(self.ctx.renderbuffer(size, 4, dtype="f4"))
            mask = self._own(self.ctx.renderbuffer(size, 1, dtype="u4"))
            depth = self._own(self.ctx.depth_renderbuffer(size))
            self._qa_fbo = self._own(self.ctx.framebuffer([color, mask], depth))
        self.draw(t, self._qa_fbo)
        w, h = self.size
        raw = self._qa_fbo.read(components=1, dtype="u4", attachment=1)
        return np.frombuffer(raw, dtype=np.uint32).reshape(h, w)[::-1]

    def capture(self, t: float) -> dict[str, NDArray[np.float32]]:
        """The vertex stage's outputs per vertex, by transform feedback (for tests)."""
        program = self.programs.get(self.sig, capture=True)
        self._set_layer_uniforms(program, t)
        write_uniform(program, "u_mvp", mvp(self.env))
        varyings = self.sig.varyings()
        floats = sum(width for _, width in varyings)
        n = len(self.env.mesh.positions)
        out_buf = self._own(self.ctx.buffer(reserve=n * floats * 4))
        vao = self._own(self.ctx.vertex_array(program, self.content))
        self.fbo.use()  # a draw needs a complete framebuffer bound, even with nothing drawn
        vao.transform(out_buf, mode=moderngl.POINTS, vertices=n)
        data = np.frombuffer(out_buf.read(), dtype=np.float32).reshape(n, floats)
        result, col = {}, 0
        for name, width in varyings:
            result[name] = data[:, col : col + width].copy()
            col += width
        return result

    def release(self) -> None:
        idle_framebuffer(self.ctx).use()
        while self.objects:
            self.objects.pop().release()
