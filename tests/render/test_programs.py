"""Program assembly: varyings declared once and generated into both stages and the capture;
a uniform the program's source does not declare is an error, not a silent skip, and one the
compiler made inactive is skipped (DESIGN §10, §24)."""

from __future__ import annotations

import re
from typing import Any

import moderngl
import numpy as np
import pytest

from renderer.effects.registry import EFFECTS
from renderer.gl.programs import Signature, assemble, link, program_cache
from renderer.gl.uniforms import MissingUniformError, declared_uniforms, write_uniform
from schemas import parse_scene
from schemas.quality import QualityKnobs
from tests.helpers import gl_job

PLANE = {"builtin": "plane", "subdivisions": 2}
ALL = [
    {"effect": "matrix", "texture": "t", "source": "normal_eye", "scroll_per_s": [1, 0]},
    {"effect": "projector", "texture": "t", "eye": [0, 1, 3], "target": [0, 0, 0]},
    {"effect": "sphere_map", "texture": "t", "mode": "reflection"},
]


def doc(layers: list[dict[str, Any]], quality: Any = "balanced") -> dict[str, Any]:
    return {
        "mesh": PLANE,
        "textures": {"t": {"builtin": "checker", "size": 8}},
        "layers": layers,
        "output": {"width": 16, "height": 16},
        "quality": quality,
    }


@pytest.mark.parametrize("stage", ["vertex", "fragment"])
@pytest.mark.parametrize("divide", ["fragment", "vertex"])
def test_varyings_match_across_stages(stage: str, divide: str) -> None:
    scene = parse_scene(doc(ALL))
    knobs = QualityKnobs(texgen_stage=stage, projective_divide=divide)  # type: ignore[arg-type]
    sig = Signature.of(list(scene.layers), knobs)
    vert, frag = assemble(sig)
    outs = set(re.findall(r"^out (\w+) (v_\w+);", vert, re.M))
    ins = set(re.findall(r"^in (\w+) (v_\w+);", frag, re.M))
    assert outs == ins and outs
    for lay in sig.layers:
        for v in lay.varyings:
            assert (v.type, lay.varying(v)) in outs
    projector = sig.layers[1]
    assert projector.stage == ("vertex" if divide == "vertex" else stage)


def test_capture_records_each_layers_declared_outputs() -> None:
    scene = parse_scene(doc(ALL))
    sig = Signature.of(list(scene.layers))
    names = [name for name, _ in sig.varyings()]
    assert names == ["v_st0", "v_stq1", "v_face1", "v_st2", "v_valid2"]
    with pytest.raises(ValueError, match="texgen_stage 'vertex'"):
        Signature.of(list(scene.layers), QualityKnobs(texgen_stage="fragment")).varyings()


@pytest.mark.gl
def test_a_uniform_the_program_lacks_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    with gl_job(doc(ALL[:1])) as (job, _, _):
        with pytest.raises(MissingUniformError, match="u_no_such0"):
            write_uniform(job.program, "u_no_such0", 1.0)
        effect = EFFECTS["matrix"]
        real = effect.uniforms

        def misspelt(layer: Any, env: Any, t: float) -> dict[str, Any]:
            u = real(layer, env, t)
            u["coord_matrx"] = u.pop("coord_matrix")
            return u

        monkeypatch.setattr(effect, "uniforms", misspelt)
        with pytest.raises(MissingUniformError, match="u_coord_matrx0"):
            job.draw(0.0)


@pytest.mark.gl
def test_capture_writes_only_texgen_uniforms() -> None:
    """The capture program has no fragment stage: its draw must not touch the sampling
    uniforms (it would fail on them), and still gets every texgen output."""
    with gl_job(doc(ALL)) as (job, _, _):
        out = job.capture(0.25)
    assert set(out) == {"v_st0", "v_stq1", "v_face1", "v_st2", "v_valid2"}
    assert all(np.isfinite(a).all() for a in out.values())


def test_declared_uniforms_reads_every_form() -> None:
    source = """
    #version 420
    uniform float u_a;  // uniform float u_commented;
    /* uniform vec2 u_block_commented; */
    layout(rgba32f) uniform writeonly image2D u_image;
    uniform highp vec3 u_b, u_c[4],
        u_d;
    uniform mat4 u_e[2] ;
    uniform int u_f = 3;
    void main() { float uniform_ish = 1.0; }
    """
    assert declared_uniforms(source) == {"u_a", "u_image", "u_b", "u_c", "u_d", "u_e", "u_f"}


def signatures() -> list[Signature]:
    """A program signature for every effect variant the agreement tests draw, alone and in
    every ordered pair, with each texgen stage."""
    from tests.render.test_coherence_combos import VARIANTS

    names = sorted(VARIANTS)
    sigs = []
    for a in names:
        for b in [None, *names]:
            layers = [VARIANTS[a]] + ([VARIANTS[b]] if b else [])
            textures = {lay["texture"]: {"builtin": "checker", "size": 8} for lay in layers}
            d = {**doc([{**lay} for lay in layers]), "textures": textures}
            for lay in d["layers"]:
                if lay.get("mapping") == "cube":
                    lay["mapping"] = "equirect"  # a cube needs faces; its GLSL is the same room
            scene = parse_scene(d)
            stage = "fragment" if len(sigs) % 2 else "vertex"
            sigs.append(Signature.of(list(scene.layers), QualityKnobs(texgen_stage=stage)))  # type: ignore[arg-type]
    return sigs


@pytest.mark.gl
def test_every_active_uniform_is_declared_in_the_source() -> None:
    """The declarations read from a program's source hold every uniform the driver reports
    active — for the forward and every re-shade program of each variant and pair (so the
    parser sees every form the templates write)."""
    from renderer.gl.context import get_context

    programs = program_cache(get_context())
    for sig in signatures():
        for variant in (
            sig,
            sig.reshading(),
            sig.reshading(lod_free=frozenset({0})),
            sig.reshading("corners"),
        ):
            program = programs.get(variant)
            active = {name for name in program if isinstance(program[name], moderngl.Uniform)}
            assert active <= program.extra, (variant, active - program.extra)


@pytest.mark.gl
def test_an_inactive_uniform_is_skipped_an_undeclared_one_refused() -> None:
    from renderer.gl.context import get_context

    ctx = get_context()
    vert = "#version 330\nin vec2 in_p;\nvoid main() { gl_Position = vec4(in_p, 0.0, 1.0); }"
    frag = (
        "#version 330\nuniform float u_used;\nuniform vec4 u_unused;\nout vec4 colour;\n"
        "void main() { colour = vec4(u_used); }"
    )
    program = link(ctx, vert, frag)
    try:
        assert program.get("u_unused", None) is None  # the compiler removed it
        write_uniform(program, "u_unused", np.ones(4))  # declared: skipped
        write_uniform(program, "u_used", 0.5)
        assert program["u_used"].value == 0.5  # type: ignore[union-attr]
        with pytest.raises(MissingUniformError, match="u_usde"):
            write_uniform(program, "u_usde", 0.5)
        bare = ctx.program(vertex_shader=vert, fragment_shader=frag)
        with pytest.raises(TypeError, match="link"):
            write_uniform(bare, "u_unused", np.ones(4))
        bare.release()
    finally:
        program.release()
