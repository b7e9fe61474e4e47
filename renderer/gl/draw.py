"""One job's GL objects: buffers, textures, samplers, targets; drawing and read-back.

Every object is created through ``JobGL._own`` and released in ``release`` (call it in
``finally``); the context and its program cache outlive the job. Probes, the QA mask and the
transform-feedback capture are in ``renderer.gl.probes``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import moderngl
import numpy as np
from numpy.typing import NDArray

from renderer.effects.registry import effect_of
from renderer.env import Env
from renderer.gl import coherence, probes, raw
from renderer.gl.coherence import Coherence
from renderer.gl.context import idle_framebuffer
from renderer.gl.programs import ProgramCache, ShaderCompileError, Signature
from renderer.gl.raw import set_wrap
from renderer.gl.targets import Targets
from renderer.gl.uniforms import MissingUniformError, declares, write_uniform, write_uniforms
from renderer.textures import Texture
from schemas.layers import LayerBase
from schemas.quality import QualityKnobs
from schemas.scene import Scene

T = TypeVar("T")
Color = tuple[float, float, float, float]
log = logging.getLogger(__name__)
# what the re-shade may raise where the forward path would not (a driver that cannot compile
# or link its programs, a GL error, a uniform no program's source declares): the job falls
# back to the forward path (DESIGN §24) and its report says why
RESHADE_ERRORS = (moderngl.Error, ShaderCompileError, MissingUniformError)

FILTERS = {
    "nearest": (moderngl.NEAREST, moderngl.NEAREST),
    "linear": (moderngl.LINEAR, moderngl.LINEAR),
    "trilinear": (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR),
}


@dataclass(frozen=True)
class FrameSpec:
    """What a frame is besides its layers: its size, background and base colour."""

    width: int
    height: int
    background: Color = (0.0, 0.0, 0.0, 0.0)
    base_color: Color = (1.0, 1.0, 1.0, 1.0)


def _reads(program: moderngl.Program, attribute: str) -> bool:
    """Whether ``program`` reads the vertex attribute (GLSL drops what a program does not
    use)."""
    return isinstance(program.get(attribute, None), moderngl.Attribute)


class JobGL:
    """Uploads what the scene's layers read, then draws frames into a float target."""

    def __init__(
        self,
        ctx: moderngl.Context,
        programs: ProgramCache,
        layers: Sequence[LayerBase],
        env: Env,
        frame: FrameSpec,
        knobs: QualityKnobs,
        *,
        bake: bool = False,
        coherent: bool = False,
    ) -> None:
        """``bake``: a job that bakes its one layer into UV space (``renderer.bake``): no
        frame targets, and no camera matrix (the triangles are placed at their uvs).
        ``coherent``: a static view whose frames are re-shaded from a visibility buffer
        (``renderer.gl.coherence``, DESIGN §21) where the GL can; ``reshading`` says whether
        it does."""
        self.ctx = ctx
        self.programs = programs
        self.layers = layers
        self.env = env
        self.frame = frame
        self.knobs = knobs
        self.size = (frame.width, frame.height)
        self.objects: list[Any] = []
        self.uploaded: list[str] = []
        self.upload_bytes = 0
        self.textures: dict[str, Any] = {}  # moderngl.Texture or TextureCube
        self.qa_fbo: moderngl.Framebuffer | None = None
        self.coherence: Coherence | None = None
        self.coherence_fallback: str | None = None  # why the re-shade gave way to forward
        self._reshade_counts = (0, 0)  # visibility passes, frames re-shaded before it did
        self.depth_units: dict[int, int] = {}  # layer → texture unit of its depth map
        self.lod_free: set[int] = set()  # the layers whose sampler ignores the LOD
        self.held_depth: list[str] = []  # keys of the context's depth maps this job draws with
        self.depth_views = {  # the depth passes the layers ask for, by layer
            i: view
            for i, layer in enumerate(layers)
            if (view := effect_of(layer).depth_view(layer, env)) is not None
        }
        self.sig = Signature.of(layers, knobs)
        if bake:
            self.sig = self.sig.baking()
        start = time.perf_counter()
        self.program = programs.get(self.sig)
        self.compile_ms = (time.perf_counter() - start) * 1e3
        samples = min(knobs.msaa, ctx.max_samples) if knobs.msaa > 1 else 0
        try:
            self.content = self._upload_mesh()
            self.ibo = self._own(ctx.buffer(env.mesh.indices.astype("i4").tobytes()))
            self.upload_bytes += env.mesh.indices.nbytes
            self.vao = self.vertex_array(self.program)
            self._bind_textures()
            self._depth_passes()
            if not bake:
                self.targets = Targets(ctx, self.size, samples, knobs.supersample, self._own)
            self.write_static(self.program, frame.base_color)
            big = (self.size[0] * knobs.supersample, self.size[1] * knobs.supersample)
            samples_used = self.targets.samples_used if not bake else 0
            triangles = len(env.mesh.indices)
            if coherent and not bake and coherence.supported(ctx, big, samples_used, triangles):
                try:
                    self._coherence()
                except RESHADE_ERRORS as exc:
                    self._fall_back(exc)
        except BaseException:
            self.release()
            raise

    @classmethod
    def for_scene(
        cls,
        ctx: moderngl.Context,
        programs: ProgramCache,
        scene: Scene,
        env: Env,
        *,
        coherent: bool = False,
    ) -> JobGL:
        """The job for a scene: its layers, output size and background, base colour and
        quality knobs."""
        out = scene.output
        frame = FrameSpec(out.width, out.height, out.background, scene.base_color)
        knobs = scene.knobs()
        return cls(ctx, programs, list(scene.layers), env, frame, knobs, coherent=coherent)

    def _coherence(self) -> None:
        """The visibility buffer and re-shade program (rasterised on the first frame)."""
        start = time.perf_counter()
        self.coherence = co = Coherence(
            self.ctx, self.programs, self.sig, self.size, self.knobs.supersample,
            self.targets.samples_used, self.frame.background, self.vertex_array, self._own,
            frozenset(self.lod_free),
        )  # fmt: skip
        self.compile_ms += (time.perf_counter() - start) * 1e3
        mesh = self.env.mesh
        attributes = {"position": self.env.centred.astype("f4")}
        if "normal" in self.sig.attributes:
            attributes["normal"] = mesh.normals.astype("f4")
        if "uv" in self.sig.attributes and mesh.uvs is not None:
            attributes["uv"] = mesh.uvs.astype("f4")
        self.upload_bytes += co.upload(mesh.indices, attributes)
        for program in co.shading:
            self.write_static(program, self.frame.base_color, mvp=co.reads_mvp(program))

    def _fall_back(self, exc: Exception) -> None:
        """The re-shade failed where the forward path would not: draw forward from now on
        (DESIGN §24), keeping what it did; its objects stay the job's until ``release``."""
        co = self.coherence
        if co is not None:
            self._reshade_counts = (co.visibility_passes, co.frames_reshaded)
        self.coherence = None
        first = (str(exc).splitlines() or [""])[0]
        self.coherence_fallback = f"{type(exc).__name__}: {first}"[:300]
        _ = self.ctx.error  # read (and so cleared) here: the forward frames are checked alone
        log.warning("frame coherence fell back to the forward path: %s", self.coherence_fallback)

    @property
    def reshading(self) -> bool:
        return self.coherence is not None

    @property
    def visibility_passes(self) -> int:
        done = self.coherence.visibility_passes if self.coherence is not None else 0
        return self._reshade_counts[0] + done

    @property
    def frames_reshaded(self) -> int:
        done = self.coherence.frames_reshaded if self.coherence is not None else 0
        return self._reshade_counts[1] + done

    @property
    def samples_used(self) -> int:
        return self.targets.samples_used

    def _own(self, obj: T) -> T:
        self.objects.append(obj)
        return obj

    # -- uploads --------------------------------------------------------------------------

    def _buffer(self, name: str, data: NDArray[Any]) -> moderngl.Buffer:
        raw = np.ascontiguousarray(data).tobytes()
        self.upload_bytes += len(raw)
        self.uploaded.append(name)
        return self._own(self.ctx.buffer(raw))

    def _upload_mesh(self) -> list[tuple[moderngl.Buffer, str, str]]:
        mesh = self.env.mesh
        attrs = self.sig.attributes
        content = []
        # every program reads positions but a bake's of a layer that reads only uvs (its
        # triangles are placed by them); a depth pass a layer asks for reads them too
        if _reads(self.program, "in_position") or self.depth_views:
            centred = self.env.centred.astype("f4")
            content.append((self._buffer("position", centred), "3f", "in_position"))
        if "normal" in attrs:
            content.append((self._buffer("normal", mesh.normals.astype("f4")), "3f", "in_normal"))
        if "uv" in attrs:
            assert mesh.uvs is not None
            content.append((self._buffer("uv", mesh.uvs.astype("f4")), "2f", "in_uv"))
        return content

    def vertex_array(self, program: moderngl.Program, *, indexed: bool = True) -> Any:
        """The mesh's buffers bound to ``program`` (owned by the job): those it reads (a bake
        of a layer that reads only uvs places its triangles by them and reads no position)."""
        content = [c for c in self.content if _reads(program, c[2])]
        if not indexed:
            return self._own(self.ctx.vertex_array(program, content))
        return self._own(
            self.ctx.vertex_array(program, content, index_buffer=self.ibo, index_element_size=4)
        )

    def _bind_textures(self) -> None:
        ctx, knobs = self.ctx, self.knobs
        for i, layer in enumerate(self.layers):
            filt = layer.filter if knobs.filter == "layer" else knobs.filter
            gl_tex = self._texture(
                layer.texture, self.env.textures[layer.texture], mip=filt == "trilinear"
            )
            sampler = self._own(ctx.sampler(texture=gl_tex))
            sampler.filter = FILTERS[filt]
            aniso = knobs.anisotropy or layer.anisotropy
            from renderer.anisotropy import sampler_anisotropy  # the one bounded path

            sampler.anisotropy = sampler_anisotropy(ctx, aniso, knobs.software_anisotropy)
            if filt != "trilinear" and sampler.anisotropy <= 1.0:  # no mip filter, isotropic
                self.lod_free.add(i)
            along = effect_of(layer).address(layer)
            if "border" in along:
                sampler.border_color = layer.border_color
            set_wrap(int(sampler._glo), *along)  # type: ignore[attr-defined]
            sampler.use(i)
            gl_tex.use(i)

    def _depth_passes(self) -> None:
        """Each depth pass a layer asks for — rendered now (its view does not change between
        frames), or the map an earlier job of this context left (``renderer.gl.depth``) —
        bound to a unit after the layers' textures and held until ``release``."""
        from renderer.gl.depth import depth_maps

        maps = depth_maps(self.ctx)
        for i, view in self.depth_views.items():
            key, depth_map = maps.acquire(view, self.env.mesh, self.vertex_array)
            self.held_depth.append(key)
            unit = len(self.layers) + len(self.depth_units)
            depth_map.texture.use(unit)
            self.depth_units[i] = unit
            self.uploaded.append(f"depth{i}")

    def _texture(self, name: str, tex: Texture, *, mip: bool) -> Any:
        """The GL texture of ``tex`` (a 2D texture, or a cube map: faces in GL's order,
        seamless filtering on for the context), uploaded once per job as half floats."""
        gl_tex = self.textures.get(name)
        if gl_tex is None:
            raw = tex.pixels.astype(np.float16).tobytes()
            size = (tex.width, tex.height)
            if tex.cube:
                gl_tex = self._own(self.ctx.texture_cube(size, 4, raw, dtype="f2"))
            else:
                gl_tex = self._own(self.ctx.texture(size, 4, raw, dtype="f2"))
            self.upload_bytes += len(raw)
            self.textures[name] = gl_tex
        if mip and gl_tex.extra != "mip":
            gl_tex.build_mipmaps()
            gl_tex.extra = "mip"
        return gl_tex

    # -- uniforms -------------------------------------------------------------------------

    def write_static(
        self, program: moderngl.Program, base_color: Color, *, mvp: bool = True
    ) -> None:
        """What does not change between frames: the base colour, the MVP (``mvp``), each
        layer's texture unit, strength and sampling uniforms."""
        if not self.sig.bake:
            write_uniform(program, "u_base_color", np.array(base_color))
            if mvp:
                write_uniform(program, "u_mvp", self.env.mvp)
        for i, layer in enumerate(self.layers):
            write_uniform(program, f"u_texture{i}", i)
            write_uniform(program, f"u_strength{i}", layer.strength)
            write_uniforms(program, effect_of(layer).sample_uniforms(layer), str(i))
            if i in self.depth_units:
                write_uniform(program, f"u_depth{i}", self.depth_units[i])

    def use_env(self, env: Env) -> None:
        """Draw with these matrices from now on (a turntable's next frame: the same mesh,
        another view)."""
        if env is not self.env:
            moved = not np.array_equal(env.mvp, self.env.mvp)
            self.env = env
            write_uniform(self.program, "u_mvp", env.mvp)
            if self.coherence is not None and moved:
                for program in self.coherence.programs:
                    if self.coherence.reads_mvp(program):
                        write_uniform(program, "u_mvp", env.mvp)
                self.coherence.invalidate()

    def write_texgen(self, program: moderngl.Program, t: float) -> None:
        """Each layer's texgen uniforms at time ``t``."""
        for i, layer in enumerate(self.layers):
            write_uniforms(program, effect_of(layer).uniforms(layer, self.env, t), str(i))

    def write_texgen_split(self, programs: Sequence[moderngl.Program], t: float) -> None:
        """Each layer's texgen uniforms at ``t`` into the programs that hold them (the
        re-shade splits a layer's GLSL between its corner pass and its shading passes): each
        into every one whose source declares it; one that none declares is an error."""
        for i, layer in enumerate(self.layers):
            for name, value in effect_of(layer).uniforms(layer, self.env, t).items():
                full = f"u_{name}{i}"
                holders = [p for p in programs if declares(p, full)]
                if not holders:
                    raise MissingUniformError(f"no re-shade program declares {full!r}")
                for program in holders:
                    write_uniform(program, full, value)

    # -- frames ---------------------------------------------------------------------------

    def draw(self, t: float, fbo: moderngl.Framebuffer | None = None) -> None:
        """Frame ``t`` into ``fbo`` (forward), or into the frame target: re-shaded where the
        job is coherent, else forward."""
        if fbo is None and self.coherence is not None:
            try:
                self.write_texgen_split(self.coherence.programs, t)
                self.coherence.draw(self.env.mvp)
                return
            except RESHADE_ERRORS as exc:
                self._fall_back(exc)
        self.write_texgen(self.program, t)
        target = fbo or self.targets.fbo
        target.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        target.clear(*self.frame.background, depth=1.0)
        self.vao.render(moderngl.TRIANGLES)

    def finish(self) -> None:
        raw.finish_without_gil()

    def read(self) -> NDArray[np.float32]:
        """The last frame, linear RGBA float32, top row first."""
        if self.coherence is not None:
            return self.coherence.targets.read()
        return self.targets.read()

    def probe(self, t: float, index: int) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        return probes.probe(self, t, index)

    def qa_mask(self, t: float) -> NDArray[np.uint32]:
        return probes.qa_mask(self, t)

    def capture(self, t: float) -> dict[str, NDArray[np.float32]]:
        return probes.capture(self, t)

    def release(self) -> None:
        idle_framebuffer(self.ctx).use()
        while self.objects:
            self.objects.pop().release()
        if self.held_depth:
            from renderer.gl.depth import depth_maps

            maps = depth_maps(self.ctx)
            while self.held_depth:
                maps.unpin(self.held_depth.pop())
