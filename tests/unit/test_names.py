"""Texture names are bounded (DESIGN §4, issue 22): at most 64 plain characters, wherever a
texture is named — a key of ``textures``, a layer's ``texture``, a cube map's faces, a
conversion's ``convert`` — and the JSON Schema states the bound."""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import pytest

from schemas import SceneError, parse_scene, parse_scene_json, scene_json_schema
from schemas.names import NAME_PATTERN

GOOD: dict[str, Any] = {
    "mesh": {"builtin": "cube"},
    "textures": {"c": {"builtin": "checker", "size": 16}},
    "layers": [{"effect": "matrix", "texture": "c"}],
}
FACES = ("px", "nx", "py", "ny", "pz", "nz")

LONG = "a" * 100_000
BAD_NAMES = [
    pytest.param(LONG, id="100000 characters"),
    pytest.param("a" * 65, id="65 characters"),
    pytest.param("a\x00b", id="NUL"),
    pytest.param("a\u200fb", id="right-to-left mark"),
    pytest.param("\u202egnp.exe", id="right-to-left override"),
    pytest.param("a\nb", id="newline"),
    pytest.param("with space", id="space"),
    pytest.param("", id="empty"),
    pytest.param(".hidden", id="leading dot"),
    pytest.param("a/b", id="slash"),
]


def named(name: str) -> dict[str, Any]:
    """GOOD with its one texture called ``name``."""
    doc = copy.deepcopy(GOOD)
    doc["textures"] = {name: doc["textures"]["c"]}
    doc["layers"][0]["texture"] = name
    return doc


def pointers(doc: dict[str, Any]) -> list[str]:
    with pytest.raises(SceneError) as err:
        parse_scene_json(json.dumps(doc))
    return [e.pointer for e in err.value.errors]


def key_pointer(name: str) -> str:
    return "/textures/" + name.replace("~", "~0").replace("/", "~1")


@pytest.mark.parametrize("name", BAD_NAMES)
def test_a_bad_texture_name_is_refused_at_its_key(name: str) -> None:
    doc = named(name)
    doc["layers"][0]["texture"] = "c"
    doc["textures"]["c"] = {"builtin": "spot"}
    assert pointers(doc) == [key_pointer(name)]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_a_bad_texture_name_is_refused_where_a_layer_names_it(name: str) -> None:
    doc = copy.deepcopy(GOOD)
    doc["layers"][0]["texture"] = name
    assert pointers(doc) == ["/layers/0/texture"]


def test_a_bad_name_is_refused_in_cube_faces_and_convert() -> None:
    doc = copy.deepcopy(GOOD)
    doc["textures"]["env"] = {"cube_faces": {**dict.fromkeys(FACES, "c"), "ny": "a\x00"}}
    assert pointers(doc) == ["/textures/env/cube_faces/ny"]
    doc = copy.deepcopy(GOOD)
    doc["textures"]["eq"] = {"convert": LONG, "from": "cube", "to": "equirect"}
    assert pointers(doc) == ["/textures/eq/convert"]


def test_the_message_says_what_a_name_may_be() -> None:
    with pytest.raises(SceneError) as err:
        parse_scene(named(LONG))
    assert err.value.errors[0].message == "must be at most 64 characters, not 100000"
    with pytest.raises(SceneError) as err:
        parse_scene(named("a\u200fb"))
    assert "letters, digits" in err.value.errors[0].message


@pytest.mark.parametrize(
    "name", ["c", "t", "grid", "uv-grid", "panorama", "Sky_2.hdr", "0", "a" * 64, "A.b-c_9"]
)
def test_a_plain_name_is_accepted(name: str) -> None:
    scene = parse_scene(named(name))
    assert list(scene.textures) == [name]
    assert scene.layers[0].texture == name


def test_cube_faces_and_convert_with_plain_names() -> None:
    doc = copy.deepcopy(GOOD)
    doc["textures"]["sky.cube"] = {"cube_faces": dict.fromkeys(FACES, "c")}
    doc["textures"]["sky-eq"] = {"convert": "sky.cube", "from": "cube", "to": "equirect"}
    doc["layers"] = [{"effect": "environment", "texture": "sky-eq"}]
    assert parse_scene(doc).layers[0].texture == "sky-eq"


def test_the_schema_states_the_bound() -> None:
    schema = scene_json_schema()
    defs = schema["$defs"]
    textures = schema["properties"]["textures"]
    assert textures["propertyNames"]["pattern"] == NAME_PATTERN
    assert textures["propertyNames"]["maxLength"] == 64
    assert "patternProperties" not in textures  # it would let other keys through
    assert "oneOf" in textures["additionalProperties"]  # the texture union, for every key
    for ref in (
        defs["MatrixLayer"]["properties"]["texture"],
        defs["EnvironmentLayer"]["properties"]["texture"],
        defs["Faces"]["properties"]["px"],
        defs["Convert"]["properties"]["convert"],
    ):
        assert ref["pattern"] == NAME_PATTERN and ref["maxLength"] == 64


def test_the_pattern_and_validation_agree() -> None:
    """The schema's pattern is the rule validation applies (a fuzzer keeps to the former)."""
    for name in ["c", "a" * 64, "a" * 65, "a b", "a\x00", "-a", "a-", "é"]:
        by_pattern = re.fullmatch(NAME_PATTERN, name) is not None
        try:
            parse_scene(named(name))
            valid = True
        except SceneError:
            valid = False
        assert by_pattern == valid, name
