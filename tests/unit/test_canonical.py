"""The canonical scene (DESIGN §11): ``parse(canonical(parse(x))) == parse(x)`` for every
valid x, over scenes generated from the published JSON Schema; strict types; the schema's
bounds are the configured limits."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from schemas import Limits, Scene, SceneError, canonical, parse_scene, parse_scene_json
from schemas.scene import scene_json_schema
from tests.jsonschema_strategy import from_schema
from tests.scenes import BASE, LAYERS, full

SMALL = Limits(  # small, but above every default (a default is validated too)
    vertices=1000,
    triangles=1000,
    output_side=256,
    frames=4,
    layers=2,
    texture_side=512,
    builtin_subdivisions=4,
    body_bytes=4096,
)


def plain(scene: Scene) -> Any:
    """A scene's values as plain JSON data (arrays included), for comparison."""
    return json.loads(canonical(scene))


def missing(given: Any, stored: Any, at: str = "") -> list[str]:
    """The JSON pointers where ``stored`` lacks a key of ``given`` or holds another value
    (numbers compare by value: 1 and 1.0 are the same JSON number). Both sides must not come
    from ``canonical()``: ``given`` is the document as a client sent it."""
    if isinstance(given, dict):
        if not isinstance(stored, dict):
            return [at or "/"]
        return [
            p
            for key, value in given.items()
            for p in (
                missing(value, stored[key], f"{at}/{key}") if key in stored else [f"{at}/{key}"]
            )
        ]
    if isinstance(given, list):
        if not isinstance(stored, list) or len(stored) != len(given):
            return [at]
        return [
            p
            for k, (g, s) in enumerate(zip(given, stored, strict=True))
            for p in missing(g, s, f"{at}/{k}")
        ]
    if isinstance(given, bool) or isinstance(stored, bool):
        return [] if given is stored else [at]
    return [] if given == stored else [at]


def same(a: Any, b: Any) -> bool:
    """Equal as parsed values, field by field, without canonical(): models of one type with
    equal fields, arrays of one dtype and shape with equal elements (pydantic's ``==`` cannot
    compare a model holding numpy arrays)."""
    if isinstance(a, BaseModel) or isinstance(b, BaseModel):
        return type(a) is type(b) and all(
            same(getattr(a, f), getattr(b, f)) for f in type(a).model_fields
        )
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
            and a.shape == b.shape and bool(np.array_equal(a, b))
        )  # fmt: skip
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return type(a) is type(b) and len(a) == len(b) and all(map(same, a, b))
    return type(a) is type(b) and bool(a == b)


def round_trips(doc: Any, limits: Limits = SMALL) -> bool:
    """The property for one draw; False when the draw is not a valid scene."""
    try:
        first = parse_scene(doc, limits)
    except SceneError:
        return False  # not a valid x: the property is about valid ones
    text = canonical(first)
    # nothing the client gave is dropped — but empty labels and a null expect, which
    # canonical() leaves out by design (a scene without them reads as it did before they
    # existed)
    given = {
        k: v
        for k, v in doc.items()
        if not (k == "labels" and v == {}) and not (k == "expect" and v is None)
    }
    assert missing(given, json.loads(text)) == []
    again = parse_scene_json(text, limits)
    assert same(again, first)
    assert plain(again) == plain(first)
    assert canonical(again) == text
    assert [type(a) for a in again.layers] == [type(a) for a in first.layers]
    assert type(again.mesh) is type(first.mesh) and type(again.quality) is type(first.quality)
    return True


def _bounded(schema: Any, bound: float) -> None:
    """Every number without a bound of its own gets ±``bound``."""
    if isinstance(schema, dict):
        if schema.get("type") == "number":
            schema.setdefault("maximum", bound) if "exclusiveMaximum" not in schema else None
            schema.setdefault("minimum", -bound) if "exclusiveMinimum" not in schema else None
        for value in schema.values():
            _bounded(value, bound)
    elif isinstance(schema, list):
        for value in schema:
            _bounded(value, bound)


def scenes_from_schema(
    bound: float | None = None,
    limits: Limits = SMALL,
    layers: tuple[str, ...] = ("MatrixLayer", "ProjectorLayer", "SphereMapLayer"),
) -> st.SearchStrategy[Any]:
    """Scenes drawn from the JSON Schema (of ``limits``), with textures the ``layers`` can
    name (a cross reference the schema cannot state), so most draws are valid; numbers within
    ±``bound`` where it is given."""
    schema = scene_json_schema(limits)
    if bound is not None:
        _bounded(schema, bound)
    schema["properties"]["textures"] = {
        "type": "object",
        "properties": {"t": schema["properties"]["textures"]["additionalProperties"]},
        "required": ["t"],
        "additionalProperties": False,
    }
    for name in layers:
        schema["$defs"][name]["properties"]["texture"] = {"const": "t"}
    return from_schema(schema)


@settings(
    max_examples=120,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(scenes_from_schema())
@example({**full("matrix_explicit")})
@example({**full("matrix_trs")})
@example({**full("projector")})
@example({**full("sphere_map")})
@example({**BASE, "layers": list(LAYERS.values())[:2], "quality": {"texgen_stage": "fragment"}})
def test_canonical_round_trip(doc: Any) -> None:
    round_trips(doc, Limits() if doc.get("textures", {}).get("grid") else SMALL)


def test_the_round_trip_sees_valid_scenes() -> None:
    """The property is only as good as its valid draws: the strategy must make valid scenes
    (counted over a run of its own, so the count does not depend on test order)."""
    valid: list[bool] = []

    @settings(
        max_examples=240, deadline=None, database=None, suppress_health_check=list(HealthCheck)
    )
    @given(scenes_from_schema())
    def draw(doc: Any) -> None:
        valid.append(round_trips(doc))

    draw()
    assert sum(valid) >= 20, f"{sum(valid)} of {len(valid)} draws were valid"


@pytest.mark.parametrize("effect", sorted(LAYERS))
def test_every_optional_field_given_is_valid_and_survives(effect: str) -> None:
    """Every key and value of the client's document is in the stored form (compared with the
    input, not with another ``canonical()``), and the stored form parses to the same scene."""
    doc = full(effect)
    scene = parse_scene(doc)
    assert missing(doc, json.loads(canonical(scene))) == []
    back = parse_scene_json(canonical(scene))
    assert back == scene


def test_explicit_matrix_with_defaults_in_the_stored_form() -> None:
    """The issue's bug: the stored JSON carries every default, and a presence check rejected
    it. Giving a TRS field *with* a matrix is still an error (by value)."""
    scene = parse_scene(full("matrix_explicit"))
    stored = json.loads(canonical(scene))
    assert stored["layers"][0]["offset"] == [0.0, 0.0]
    parse_scene_json(canonical(scene))
    doc = copy.deepcopy(full("matrix_explicit"))
    doc["layers"][0]["offset"] = [0.5, 0]
    with pytest.raises(SceneError) as err:
        parse_scene(doc)
    assert err.value.errors[0].pointer == "/layers/0/offset"


def test_canonical_is_sorted_compact_and_shortest() -> None:
    text = canonical(parse_scene({"mesh": {"builtin": "cube"}, "base_color": [0.1, 1, 1, 1]}))
    assert " " not in text.replace("uv-grid", "")
    data = json.loads(text)
    assert list(data) == sorted(data)
    assert '"base_color":[0.1,1.0,1.0,1.0]' in text


@pytest.mark.parametrize(
    ("patch", "ptr"),
    [
        ({"mesh": {"builtin": "sphere", "subdivisions": "4"}}, "/mesh/subdivisions"),
        ({"textures": {"t": {"builtin": "checker", "linear": "yes"}}}, "/textures/t/linear"),
        ({"textures": {"t": {"builtin": "checker", "linear": 0}}}, "/textures/t/linear"),
        ({"frames": {"count": True}}, "/frames/count"),
        ({"output": {"width": 16.5}}, "/output/width"),
        ({"base_color": ["1", 1, 1, 1]}, "/base_color/0"),
    ],
)
def test_no_silent_coercion(patch: dict[str, Any], ptr: str) -> None:
    with pytest.raises(SceneError) as err:
        parse_scene({"mesh": {"builtin": "cube"}, **patch})
    assert [e.pointer for e in err.value.errors] == [ptr]


def test_schema_bounds_are_the_configured_limits() -> None:
    limits = Limits(output_side=640, frames=12, layers=3, texture_side=128)
    schema = scene_json_schema(limits)
    defs = schema["$defs"]
    assert defs["Output"]["properties"]["width"]["maximum"] == 640
    assert defs["Output"]["properties"]["formats"]["uniqueItems"] is True
    assert defs["CountFrames"]["properties"]["count"]["maximum"] == 12
    assert defs["TimesFrames"]["properties"]["times"]["maxItems"] == 12
    assert schema["properties"]["layers"]["maxItems"] == 3
    assert defs["BuiltinTexture"]["properties"]["size"]["maximum"] == 128
    assert defs["BuiltinMesh"]["properties"]["subdivisions"]["maximum"] == 256
    # and validation enforces exactly those bounds
    parse_scene({"mesh": {"builtin": "cube"}, "output": {"width": 640}}, limits)
    with pytest.raises(SceneError):
        parse_scene({"mesh": {"builtin": "cube"}, "output": {"width": 641}}, limits)


def test_work_budget_bounds_the_product() -> None:
    """Each limit alone holds (1000 frames, 4096²) but their product is refused, naming it."""
    doc = {
        "mesh": {"builtin": "cube"},
        "frames": {"count": 1000},
        "output": {"width": 4096, "height": 4096, "formats": ["png", "exr"]},
    }
    with pytest.raises(SceneError) as err:
        parse_scene(doc)
    assert err.value.errors[0].pointer == "/frames/count"
    assert "work budget" in err.value.errors[0].message
    parse_scene({**doc, "frames": {"count": 60}})
    with pytest.raises(SceneError) as err:
        parse_scene({**doc, "frames": {"count": 60}}, Limits(output_bytes=10**9))
    assert "TEXGEN_LIMIT_OUTPUT_BYTES" in err.value.errors[0].message
