"""An effect is one room (DESIGN §10): each registered effect is complete, and its name appears
nowhere in the product outside its own schema and effect modules."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from renderer.effects.registry import EFFECTS
from renderer.gl.programs import Signature
from renderer.inputs import load_inputs
from schemas import parse_scene
from schemas.layers import EFFECT_NAMES, LAYER_MODELS, effect_name

ROOT = Path(__file__).resolve().parents[2]
PRODUCT = ("renderer", "schemas", "service", "testing")
GLSL = ROOT / "renderer" / "glsl"

# one scene per effect, every option at a non-default value where that changes the code
OPTIONS = {
    "matrix": {"source": "normal_eye", "scroll_per_s": [0.5, 0.25]},
    "projector": {"eye": [2, 1, 3], "target": [0, 0, 0], "backface": "lighting"},
    "sphere_map": {"mode": "normal"},
    "environment": {"mapping": "dual_paraboloid", "vector": "normal", "rotate_y_deg": 30},
}


def own_files(name: str) -> set[Path]:
    return {
        ROOT / "schemas" / "layers" / f"{name}.py",
        ROOT / "renderer" / "effects" / f"{name}.py",
    }


def test_every_schema_model_has_an_effect_and_back() -> None:
    assert sorted(EFFECTS) == sorted(EFFECT_NAMES)
    assert {e.schema for e in EFFECTS.values()} == set(LAYER_MODELS)
    for name, effect in EFFECTS.items():
        assert effect_name(effect.schema) == name == effect.name


def test_effect_names_appear_only_in_their_own_modules() -> None:
    """A string literal equal to an effect's name, anywhere in the product's Python outside
    that effect's schema and effect modules, is a switch on the name: ask the effect."""
    found = []
    for package in PRODUCT:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if (
                    isinstance(node, ast.Constant)
                    and node.value in EFFECT_NAMES
                    and path not in own_files(str(node.value))
                ):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.value!r}")
    assert found == []


def test_the_base_templates_name_no_effect() -> None:
    for path in GLSL.glob("*.glsl"):
        text = path.read_text()
        for name in EFFECT_NAMES:
            assert f'"{name}"' not in text and f"'{name}'" not in text, path.name


def test_the_name_test_would_catch_a_switch() -> None:
    """The check above fails on the pattern it exists to stop."""
    code = "if layer.effect == 'projector':\n    pass\n"
    hits = [
        n.value
        for n in ast.walk(ast.parse(code))
        if isinstance(n, ast.Constant) and n.value in EFFECT_NAMES
    ]
    assert hits == ["projector"]


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_every_effect_has_its_glsl(name: str) -> None:
    for part in ("vert", "fn", "frag"):
        assert (GLSL / "effects" / f"{name}.{part}.glsl").is_file(), part


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_every_effect_has_finite_coordinates(name: str) -> None:
    effect = EFFECTS[name]
    scene = parse_scene(
        {
            "mesh": {"builtin": "sphere", "subdivisions": 2},
            "textures": {"t": {"builtin": "checker", "size": 8}},
            "layers": [{"effect": name, "texture": "t", **OPTIONS[name]}],
        }
    )
    inputs = load_inputs(scene)
    layer = scene.layers[0]
    coords, valid = effect.coords(layer, inputs.env, inputs.env.vertices, 0.75)
    n = len(inputs.mesh.positions)
    assert coords.shape == (n, len(effect.components)) and valid.shape == (n,)
    assert np.isfinite(coords).all() and valid.any()
    frag = effect.fragment(layer, inputs.env, inputs.env.vertices, 0.75)
    assert frag.st.shape == (n, 2) and np.isfinite(frag.st).all()
    sig = Signature.of([layer])
    assert sig.layers[0].effect == name and sig.layers[0].outputs
    hash(sig)  # the options are hashable: the program cache is keyed by them


@pytest.mark.assets
@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_every_effect_has_a_golden_image(name: str, assets: Path) -> None:
    import json

    golden = Path(__file__).resolve().parents[1] / "render" / "golden"  # a texgen test suite
    used = {
        layer["effect"]
        for case in golden.glob("*.json")
        for layer in json.loads(case.read_text()).get("layers", [])
    }
    assert name in used
