"""Shader programs assembled from the layers a scene uses, compiled once per signature.

A signature is, per layer, its effect, its named shader options, where its texgen runs and its
combine mode, plus the attribute set; animated values are uniforms, never template inputs.
The GLSL lives in ``renderer/glsl/`` (Jinja templates with StrictUndefined: a missing variable
fails loudly); each effect's in ``glsl/effects/`` (see ``renderer.effects.base``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cache
from typing import Any

import jinja2
import moderngl

from renderer.constants import EPS_M, EPS_N2_GLSL, EPS_Q, EPS_RIM
from renderer.effects.base import Varying
from renderer.effects.registry import attributes_read, effect_of
from renderer.gl.uniforms import declared_uniforms
from schemas.layers import LayerBase
from schemas.quality import QualityKnobs

CORNER_WIDTH = 4096  # texels a row of the re-shade's per-corner mesh textures
SAMPLING_SITES = 2  # call sites of the sampling wrapper an effect may use (glsl/sampling.glsl)
MAIN_DEPTH = 0.5  # NDC depth of the re-shade's full-screen pass (window 0.75)


@dataclass(frozen=True)
class LayerSig:
    """One layer's part of a program: ``options`` is its effect's named options, ``stage``
    where its texgen runs, ``inputs``/``outputs`` its varyings (``renderer.effects.base``)."""

    index: int
    effect: str
    options: Any
    stage: str
    inputs: tuple[Varying, ...]
    outputs: tuple[Varying, ...]
    combine: str
    sampler: str = "sampler2D"  # the GLSL type of its texture

    @property
    def bit(self) -> int:
        return 1 << self.index

    @property
    def varyings(self) -> tuple[Varying, ...]:
        """What passes from the vertex to the fragment stage: the outputs where texgen runs
        per vertex, else the inputs."""
        return self.outputs if self.stage == "vertex" else self.inputs

    def varying(self, v: Varying) -> str:
        return f"v_{v.name}{self.index}"

    def varyings_of(self, vs: tuple[Varying, ...]) -> str:
        return ", ".join(self.varying(v) for v in vs)

    @staticmethod
    def names(vs: tuple[Varying, ...]) -> str:
        return ", ".join(v.name for v in vs)


@dataclass(frozen=True)
class Slot:
    """A varying's place in a triangle's texels of the corner pass's output: for each of
    its components, the (texel, channel) of its value at corners 0, 1, 2 — component c of
    the varying whose floats start at ``offset`` is float 3 · (offset + c) + k of the
    triangle's, four a texel, so that the three corners' values of a component lie together
    (the re-shade interpolates them with one dot product)."""

    name: str
    type: str
    layer: int  # whose varying
    components: tuple[tuple[tuple[int, str], ...], ...]


@dataclass(frozen=True)
class Signature:
    """What a program is compiled from: the layers' parts and the attributes read.
    The knobs that change shader code (``texgen_stage``, ``projective_divide``) reach it
    through each effect's options and stage, so a knob no layer uses never splits the
    cache."""

    layers: tuple[LayerSig, ...]
    attributes: frozenset[str]
    probe: int | None = None  # a layer whose per-pixel (s, t) the program also writes
    bake: bool = False  # draw in UV space the one layer's colour × strength (DESIGN §14)
    # a re-shade from a visibility buffer (DESIGN §21, ``renderer.gl.coherence``), not the
    # forward program
    reshade: bool = False
    # which of its programs: "main" (the frame), "corners" (each frame's varyings per
    # triangle corner, which it interpolates)
    reshade_pass: str = "main"
    # the layers whose sampler ignores the LOD (no mip filter, anisotropy 1): the re-shade
    # samples them at level 0, without derivatives (``glsl/sampling.glsl``)
    lod_free: frozenset[int] = frozenset()

    def probing(self, index: int) -> Signature:
        return replace(self, probe=index)

    def reshading(self, step: str = "main", lod_free: frozenset[int] = frozenset()) -> Signature:
        """A re-shade program of the same layers (``step``: see ``reshade_pass``;
        ``lod_free``: see there)."""
        return replace(self, reshade=True, reshade_pass=step, lod_free=lod_free)

    def packing(self) -> list[Slot]:
        """Where each layer's varyings lie in a triangle's RGBA texels of the corner pass's
        output (``Slot``): every layer's, in order, densely."""
        slots, offset = [], 0
        for lay in self.layers:
            for v in lay.varyings:
                floats = [[3 * (offset + c) + k for k in range(3)] for c in range(v.floats)]
                comps = tuple(tuple((f // 4, "xyzw"[f % 4]) for f in fs) for fs in floats)
                slots.append(Slot(lay.varying(v), v.type, lay.index, comps))
                offset += v.floats
        return slots

    def packed_texels(self) -> int:
        """RGBA texels a triangle's varyings take in the corner pass's output."""
        floats = sum(v.floats for lay in self.layers for v in lay.varyings)
        return -(-3 * floats // 4)

    def baking(self) -> Signature:
        """The program that bakes its one layer: triangles placed at their uvs (which it
        therefore reads), the layer's colour × strength where it applies, 0 elsewhere."""
        if len(self.layers) != 1:
            raise ValueError("a bake program holds exactly one layer")
        return replace(self, attributes=self.attributes | {"uv"}, bake=True)

    @staticmethod
    def of(layers: Sequence[LayerBase], knobs: QualityKnobs | None = None) -> Signature:
        knobs = knobs or QualityKnobs()
        sigs = []
        for i, layer in enumerate(layers):
            effect = effect_of(layer)
            options = effect.options(layer, knobs)
            sigs.append(
                LayerSig(
                    index=i,
                    effect=effect.name,
                    options=options,
                    stage=effect.stage(options, knobs.texgen_stage),
                    inputs=effect.inputs(options),
                    outputs=effect.outputs(options),
                    combine=layer.combine,
                    sampler=effect.sampler(options),
                )
            )
        return Signature(tuple(sigs), attributes_read(layers))

    def varyings(self) -> list[tuple[str, int]]:
        """(name, float count) of what a transform-feedback capture of the vertex stage
        records, in order: every layer's outputs (so every layer's texgen must run per
        vertex)."""
        out: list[tuple[str, int]] = []
        for lay in self.layers:
            if lay.stage != "vertex":
                raise ValueError("capture needs texgen_stage 'vertex'")
            out += [(lay.varying(v), v.floats) for v in lay.outputs]
        return out


@cache
def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("renderer", "glsl"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def assemble(sig: Signature) -> tuple[str, str]:
    """(vertex source, fragment source) for a signature."""
    env = _env()
    values = {
        "layers": sig.layers,
        "attributes": sig.attributes,
        "probe": sig.probe,
        "bake": sig.bake,
        "combines": sorted({lay.combine for lay in sig.layers}),
        "eps_q": f"{EPS_Q:.9e}",
        "eps_m": f"{EPS_M:.9e}",
        "eps_n2": f"{EPS_N2_GLSL:.9e}",
        "eps_rim2": f"{EPS_RIM * EPS_RIM:.9e}",
        "reshade": sig.reshade,
        "lod_free": sig.lod_free,
        "sites": SAMPLING_SITES,
        "packing": sig.packing() if sig.reshade else [],
        "packs": sig.packed_texels(),
        "corner_width": CORNER_WIDTH,
    }
    if sig.reshade:
        return (
            env.get_template("fullscreen.vert.glsl").render(depth=MAIN_DEPTH),
            env.get_template(
                "corners.frag.glsl" if sig.reshade_pass == "corners" else "reshade.frag.glsl"
            ).render(values),
        )
    return (
        env.get_template("base.vert.glsl").render(values),
        env.get_template("base.frag.glsl").render(values),
    )


def utility_program(
    ctx: moderngl.Context, name: str, *, vertex: str | None = None, **values: int
) -> moderngl.Program:
    """A fixed helper program (``downsample``), compiled once per context and template
    ``values``; ``vertex`` names its vertex template when it is not ``name``'s."""
    cache = program_cache(ctx)
    key = (name, vertex, *sorted(values.items()))
    program = cache.utilities.get(key)
    if program is None:
        env = _env()
        program = link(
            ctx,
            env.get_template(f"{vertex or name}.vert.glsl").render(values),
            env.get_template(f"{name}.frag.glsl").render(values),
        )
        cache.utilities[key] = program
    return program


def numbered(source: str) -> str:
    return "\n".join(f"{i:4d}  {line}" for i, line in enumerate(source.splitlines(), 1))


class ShaderCompileError(RuntimeError):
    pass


def link(
    ctx: moderngl.Context, vert: str, frag: str | None = None, varyings: Sequence[str] = ()
) -> moderngl.Program:
    """The one place a program is built: compiled and linked, with the uniform names its
    source declares recorded on it (``program.extra``), which ``renderer.gl.uniforms``
    consults to tell an inactive uniform (skipped) from an undeclared one (an error)."""
    try:
        program = ctx.program(vertex_shader=vert, fragment_shader=frag, varyings=tuple(varyings))
    except moderngl.Error as exc:
        listing = f"\n--- vertex ---\n{numbered(vert)}"
        if frag is not None:
            listing += f"\n--- fragment ---\n{numbered(frag)}"
        raise ShaderCompileError(f"{exc}{listing}") from None
    program.extra = declared_uniforms(vert, *([frag] if frag is not None else []))
    return program


class ProgramCache:
    """Compiled programs of one context, keyed by signature (and capture mode)."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._programs: dict[tuple[Signature, bool], moderngl.Program] = {}
        self.utilities: dict[tuple[Any, ...], moderngl.Program] = {}
        self.compiled = 0
        self.hits = 0

    def get(self, sig: Signature, *, capture: bool = False) -> moderngl.Program:
        key = (sig, capture)
        program = self._programs.get(key)
        if program is not None:
            self.hits += 1
            return program
        vert, frag = assemble(sig)
        if capture:
            program = link(self.ctx, vert, varyings=[name for name, _ in sig.varyings()])
        else:
            program = link(self.ctx, vert, frag)
        self.compiled += 1
        self._programs[key] = program
        return program

    def release(self) -> None:
        for program in [*self._programs.values(), *self.utilities.values()]:
            program.release()
        self._programs.clear()
        self.utilities.clear()


_caches: dict[int, ProgramCache] = {}


def program_cache(ctx: moderngl.Context) -> ProgramCache:
    """The context's program cache: one per process, like the context, kept across jobs."""
    cache = _caches.get(id(ctx))
    if cache is None:
        cache = _caches[id(ctx)] = ProgramCache(ctx)
    return cache
