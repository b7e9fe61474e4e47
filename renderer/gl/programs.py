"""Shader programs assembled from the layers a scene uses, compiled once per signature.

A signature is the tuple of (effect, its shader-relevant settings, combine mode) per layer,
plus the attribute set; animated values are uniforms, never template inputs. The GLSL lives in
``renderer/glsl/`` (Jinja templates with StrictUndefined: a missing variable fails loudly).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import jinja2
import moderngl

from renderer.constants import EPS_M, EPS_N2_GLSL, EPS_Q, EPS_RIM
from renderer.layers import LayerSpec, attributes_read, effect_of


@dataclass(frozen=True)
class LayerSig:
    index: int
    effect: str
    snippet: str
    sig: tuple[Any, ...]
    combine: str

    @property
    def bit(self) -> int:
        return 1 << self.index


@dataclass(frozen=True)
class Signature:
    """What a program is compiled from. ``stage`` (``vertex`` | ``fragment``: where texgen runs)
    and ``divide`` (``fragment`` | ``vertex``: where projective coordinates are divided by q)
    are the quality knobs that change shader code; ``divide`` is normalised to ``fragment``
    when no layer is a projector, so it never splits the cache for nothing."""

    layers: tuple[LayerSig, ...]
    attributes: frozenset[str]
    stage: str = "vertex"
    divide: str = "fragment"
    probe: int | None = None  # a layer whose per-pixel (s, t) the program also writes

    def probing(self, index: int) -> Signature:
        return Signature(self.layers, self.attributes, self.stage, self.divide, index)

    @staticmethod
    def of(
        layers: list[LayerSpec], *, stage: str = "vertex", divide: str = "fragment"
    ) -> Signature:
        if not any(layer.effect == "projector" for layer in layers):
            divide = "fragment"
        sigs = tuple(
            LayerSig(
                i,
                layer.effect,
                effect_of(layer).snippet,
                effect_of(layer).signature(layer),
                layer.combine,
            )
            for i, layer in enumerate(layers)
        )
        return Signature(sigs, attributes_read(layers), stage, divide)

    def varyings(self) -> list[tuple[str, int]]:
        """(name, float count) of what a transform-feedback capture of the vertex stage
        records, in order (vertex-stage texgen only: otherwise there is nothing per vertex)."""
        if self.stage != "vertex":
            raise ValueError("capture needs texgen_stage 'vertex'")
        out: list[tuple[str, int]] = []
        for lay in self.layers:
            i = lay.index
            if lay.effect == "projector":
                if self.divide == "vertex":
                    out += [(f"v_st{i}", 2), (f"v_ok{i}", 1), (f"v_rq{i}", 1)]
                else:
                    out.append((f"v_stq{i}", 4))
                if lay.sig[0] != "none":
                    out.append((f"v_face{i}", 1))
            else:
                out.append((f"v_st{i}", 2))
                if lay.effect == "sphere_map":
                    out.append((f"v_valid{i}", 1))
        return out


@cache
def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("renderer", "glsl"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )


def assemble(sig: Signature) -> tuple[str, str]:
    """(vertex source, fragment source) for a signature."""
    env = _env()
    values = {
        "layers": sig.layers,
        "attributes": sig.attributes,
        "stage": sig.stage,
        "divide": sig.divide,
        "probe": sig.probe,
        "combines": sorted({lay.combine for lay in sig.layers}),
        "eps_q": f"{EPS_Q:.9e}",
        "eps_m": f"{EPS_M:.9e}",
        "eps_n2": f"{EPS_N2_GLSL:.9e}",
        "eps_rim2": f"{EPS_RIM * EPS_RIM:.9e}",
    }
    return (
        env.get_template("base.vert.glsl").render(values),
        env.get_template("base.frag.glsl").render(values),
    )


def utility_program(ctx: moderngl.Context, name: str) -> moderngl.Program:
    """A fixed helper program (``downsample``), compiled once per context."""
    cache = program_cache(ctx)
    program = cache.utilities.get(name)
    if program is None:
        env = _env()
        program = ctx.program(
            vertex_shader=env.get_template(f"{name}.vert.glsl").render(),
            fragment_shader=env.get_template(f"{name}.frag.glsl").render(),
        )
        cache.utilities[name] = program
    return program


def numbered(source: str) -> str:
    return "\n".join(f"{i:4d}  {line}" for i, line in enumerate(source.splitlines(), 1))


class ShaderCompileError(RuntimeError):
    pass


class ProgramCache:
    """Compiled programs of one context, keyed by signature (and capture mode)."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._programs: dict[tuple[Signature, bool], moderngl.Program] = {}
        self.utilities: dict[str, moderngl.Program] = {}
        self.compiled = 0
        self.hits = 0

    def get(self, sig: Signature, *, capture: bool = False) -> moderngl.Program:
        key = (sig, capture)
        program = self._programs.get(key)
        if program is not None:
            self.hits += 1
            return program
        vert, frag = assemble(sig)
        try:
            if capture:
                program = self.ctx.program(
                    vertex_shader=vert, varyings=tuple(name for name, _ in sig.varyings())
                )
            else:
                program = self.ctx.program(vertex_shader=vert, fragment_shader=frag)
        except moderngl.Error as exc:
            raise ShaderCompileError(
                f"{exc}\n--- vertex ---\n{numbered(vert)}\n--- fragment ---\n{numbered(frag)}"
            ) from None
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
