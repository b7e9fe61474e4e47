"""Program assembly: varyings declared once and generated into both stages and the capture;
a uniform a program lacks is an error, not a silent skip."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from renderer.effects.registry import EFFECTS
from renderer.gl.programs import Signature, assemble
from renderer.gl.uniforms import MissingUniformError, write_uniform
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
