"""The re-shade's derivatives (DESIGN §29, glsl/sampling.glsl): each pixel shades only its own
triangles, and its mip selection is the forward path's — on minified, trilinear textures where
the LOD decides the colour, for every effect × MSAA 0/4 × texgen stage; the derivative
convention of this GL that the wrapper reproduces; no effect's GLSL differentiating by
itself; and layers whose sampler ignores the LOD re-shaded without probe rounds."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
import pytest

from renderer.gl.context import get_context, idle_framebuffer
from renderer.gl.draw import JobGL
from renderer.gl.programs import Signature, assemble, program_cache
from renderer.inputs import load_inputs
from schemas import parse_scene
from tests.render.test_coherence import PSNR_MIN, SCROLL, agree, frames, psnr, render, scene_doc
from tests.render.test_environment import env_textures

EFFECTS_DIR = Path(__file__).resolve().parents[2] / "renderer" / "glsl" / "effects"
FINE = {"builtin": "uv-grid", "size": 256}  # ~10 texels a pixel on the 40² sphere: LOD ≈ 3
MINIFIED: dict[str, list[dict[str, Any]]] = {
    "matrix_uv": [{**SCROLL, "texture": "fine", "combine": "replace", "strength": 1}],
    "matrix_position_eye": [
        {"effect": "matrix", "texture": "fine", "source": "position_eye", "scale": [2, 2]},
        SCROLL,
    ],
    "sphere_map_reflection": [
        {"effect": "sphere_map", "texture": "fine", "mode": "reflection"},
        SCROLL,
    ],
    "projector": [
        {"effect": "projector", "texture": "fine", "eye": [1.5, 1, 2.5], "target": [0, 0, 0]},
        SCROLL,
    ],
    **{
        f"environment_{m}": [{"effect": "environment", "texture": "env", "mapping": m}, SCROLL]
        for m in ("equirect", "cube", "dual_paraboloid")
    },
}


def minified(effect: str, **quality: Any) -> dict[str, Any]:
    layers = MINIFIED[effect]
    doc = scene_doc(layers, **quality)
    doc["textures"]["fine"] = FINE
    if effect.startswith("environment"):
        doc["textures"].update(env_textures(layers[0]["mapping"], 128))
    return doc


@pytest.mark.gl
@pytest.mark.parametrize("stage", ["vertex", "fragment"])
@pytest.mark.parametrize("msaa", [0, 4])
@pytest.mark.parametrize("effect", sorted(MINIFIED))
def test_mip_selection_matches_forward(effect: str, msaa: int, stage: str, tmp_path: Path) -> None:
    """auto agrees with off where the LOD decides the colour: the same frame without mip
    filtering is far from it."""
    doc = minified(effect, msaa=msaa, texgen_stage=stage)
    for k, db in enumerate(agree(doc, tmp_path)):
        assert db >= PSNR_MIN, f"frame {k}: {db:.1f} dB"
    flat = minified(effect, msaa=msaa, texgen_stage=stage, filter="linear")
    render(flat, tmp_path / "flat", "off")
    mipped, base = frames(tmp_path / "off", 1)[0], frames(tmp_path / "flat", 1)[0]
    assert psnr(mipped, base) < 40.0  # the LOD matters here


def coherent_job_lod_free(doc: dict[str, Any]) -> frozenset[int]:
    scene = parse_scene(doc)
    ctx = get_context()
    job = JobGL.for_scene(ctx, program_cache(ctx), scene, load_inputs(scene).env, coherent=True)
    try:
        assert job.coherence is not None
        return job.coherence.lod_free
    finally:
        job.release()


@pytest.mark.gl
@pytest.mark.parametrize("msaa", [0, 4])
def test_lod_free_layers_have_no_probe_rounds(msaa: int, tmp_path: Path) -> None:
    """A sampler without mip filtering samples level 0: no probe rounds, the same frames."""
    doc = minified("matrix_uv", msaa=msaa, filter="linear")
    for k, db in enumerate(agree(doc, tmp_path)):
        assert db >= PSNR_MIN, f"frame {k}: {db:.1f} dB"
    scene = parse_scene(doc)
    for filt, free in (("linear", {0}), ("nearest", {0}), ("trilinear", set())):
        assert coherent_job_lod_free({**doc, "quality": {**doc["quality"], "filter": filt}}) == free
    sig = Signature.of(list(scene.layers), scene.knobs())
    probing = assemble(sig.reshading())[1]
    lod_free = assemble(sig.reshading(lod_free=frozenset({0})))[1]
    assert "g_round = 1;" in probing and "textureGrad" in probing
    assert "g_round = 1;" not in lod_free and "textureGrad" not in lod_free


@pytest.mark.parametrize("path", sorted(EFFECTS_DIR.glob("*.glsl")), ids=lambda p: p.name)
def test_effects_sample_through_the_wrapper(path: Path) -> None:
    """No effect's GLSL takes an implicit derivative itself: the wrapper (tex{i}, ddx{i},
    ddy{i} in glsl/sampling.glsl) does, so that the re-shade can give them."""
    implicit = r"\b(texture|textureProj\w*|textureOffset|dFdx\w*|dFdy\w*|fwidth\w*)\s*\("
    assert not re.findall(implicit, path.read_text())


QUAD_PROBE = """#version 330 core
layout(location = 0) out vec4 f_out;
uniform sampler2D u_tex;
uniform int u_mode;
// a coordinate whose derivatives change from pixel to pixel
vec2 st_at(vec2 p) { return (p * p * vec2(0.37, 0.23) + p.yx * p * 0.05 + 3.0 * p) / 16.0; }
void main() {
    vec2 p = gl_FragCoord.xy;
    vec2 st = st_at(p);
    vec2 tl = st_at(floor(p * 0.5) * 2.0 + 0.5);
    vec2 tr = st_at(floor(p * 0.5) * 2.0 + vec2(1.5, 0.5));
    vec2 bl = st_at(floor(p * 0.5) * 2.0 + vec2(0.5, 1.5));
    if (u_mode == 0) f_out = texture(u_tex, st);
    else if (u_mode == 1) f_out = textureGrad(u_tex, st, tr - tl, bl - tl);
    else if (u_mode == 2) f_out = vec4(dFdx(st), dFdy(st));
    else f_out = textureGrad(u_tex, st, dFdx(st), dFdy(st));  // each pixel's own differences
}
"""


@pytest.mark.gl
def test_the_derivative_convention_the_wrapper_reproduces() -> None:
    """On this GL (llvmpipe) texture() samples as textureGrad does with the quad's top-right
    − top-left and bottom-left − top-left (to a few units in the last place; each pixel's own
    row and column differences would not do); dFdx is the pixel's row partner's difference,
    dFdy its column partner's (glsl/sampling.glsl takes these)."""
    ctx = get_context()
    if "llvmpipe" not in ctx.info["GL_RENDERER"]:
        pytest.skip("the wrapper reproduces llvmpipe's convention")
    size = 32
    vert = (
        "#version 330 core\nvoid main() { vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);"
        " gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }"
    )
    program = ctx.program(vertex_shader=vert, fragment_shader=QUAD_PROBE)
    rng = np.random.default_rng(3)
    tex = ctx.texture((256, 256), 4, dtype="f4")
    tex.build_mipmaps()
    for level in range(9):  # each level its own values: the LOD shows in the colour
        side = 256 >> level
        tex.write((rng.random((side, side, 4)) + level).astype("f4").tobytes(), level=level)
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    color = ctx.renderbuffer((size, size), 4, dtype="f4")
    fbo = ctx.framebuffer([color])
    vao = ctx.vertex_array(program, [])
    try:
        tex.use(0)
        program["u_tex"] = 0
        out = []
        for mode in range(4):
            program["u_mode"] = mode
            fbo.use()
            fbo.clear()
            vao.render(moderngl.TRIANGLES, vertices=3)
            raw = fbo.read(components=4, dtype="f4")
            out.append(np.frombuffer(raw, np.float32).reshape(size, size, 4))
        np.testing.assert_allclose(out[1], out[0], rtol=1e-6, atol=0)  # a few ulp at most
        assert np.abs(out[3] - out[0]).max() > 1e-2  # a level is its value + 0…1
        p = np.mgrid[0:size, 0:size][::-1].transpose(1, 2, 0) + 0.5  # (x, y) per pixel
        st = ((p * p * [0.37, 0.23] + p[..., ::-1] * p * 0.05 + 3.0 * p) / 16.0).astype("f4")
        dx = np.repeat(st[:, 1::2] - st[:, 0::2], 2, axis=1)  # each row's own pair
        dy = np.repeat(st[1::2] - st[0::2], 2, axis=0)  # each column's own pair
        np.testing.assert_allclose(out[2][..., :2], dx, rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(out[2][..., 2:], dy, rtol=1e-4, atol=1e-5)
    finally:
        idle_framebuffer(ctx).use()  # never leave the context on a deleted framebuffer
        for obj in (vao, fbo, color, tex, program):
            obj.release()
        assert ctx.error == "GL_NO_ERROR"


@pytest.mark.gl
def test_more_triangles_than_an_entry_holds_draws_forward(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An entry holds triangle + 1 in 24 bits; a mesh with more triangles draws forward."""
    from renderer.gl import coherence

    doc = minified("matrix_uv", msaa=0)
    triangles = len(load_inputs(parse_scene(doc)).env.mesh.indices)
    monkeypatch.setattr(coherence, "MAX_TRIANGLES", triangles - 1)
    assert render(doc, tmp_path / "over", "auto")["work"]["frames_reshaded"] == 0
    monkeypatch.setattr(coherence, "MAX_TRIANGLES", triangles)
    assert render(doc, tmp_path / "at", "auto")["work"]["frames_reshaded"] == 2
