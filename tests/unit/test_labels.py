"""A scene's ``labels`` (DESIGN §18): at most 16 short, plain pairs; metadata of the job,
not render input — ``canonical`` writes them only when there are some, ``render_canonical``
never, so a scene's result key does not depend on them."""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas import (
    SceneError,
    canonical,
    parse_scene,
    parse_scene_json,
    render_canonical,
    scene_json_schema,
)
from schemas.names import LABEL_KEY_PATTERN, LABEL_VALUE_PATTERN, MAX_LABELS

SMALL: dict[str, Any] = {
    "mesh": {"builtin": "cube"},
    "textures": {"c": {"builtin": "checker", "size": 16}},
    "layers": [{"effect": "matrix", "texture": "c"}],
}
# canonical(SMALL) as written before labels existed (at 642a9f7): a scene without labels keeps
# its canonical form, hence its result key. (A new field with a default changes this text on
# purpose, and every result key with it: update it then.)
SMALL_CANONICAL = (
    '{"base_color":[1.0,1.0,1.0,1.0],"camera":{"aspect":null,"eye":[0.0,0.0,3.0],"far":100.0,'
    '"fov_y_deg":45.0,"near":0.1,"orbit":null,"target":[0.0,0.0,0.0],"up":[0.0,1.0,0.0]},'
    '"frames":{"times":[0.0]},"layers":[{"address":"repeat","anisotropy":1,'
    '"border_color":[0.0,0.0,0.0,0.0],"center":[0.5,0.5],"combine":"modulate",'
    '"effect":"matrix","filter":"trilinear","matrix":null,"offset":[0.0,0.0],"rotate_deg":0.0,'
    '"rotate_deg_per_s":0.0,"scale":[1.0,1.0],"scroll_per_s":[0.0,0.0],"source":"uv",'
    '"strength":1.0,"texture":"c"}],"mesh":{"builtin":"cube","subdivisions":4},'
    '"model":{"rotate_deg":[0.0,0.0,0.0],"scale":[1.0,1.0,1.0],"translate":[0.0,0.0,0.0]},'
    '"output":{"background":[0.0,0.0,0.0,0.0],"bake":[],"exr_type":"half","formats":["png"],'
    '"fps":null,"height":256,"npz_compression":false,"png_bits":8,"texcoords":"npz",'
    '"width":256},"quality":"balanced","report":{"accuracy":false,"accuracy_samples":4,'
    '"mask":false},"textures":{"c":{"builtin":"checker","linear":false,"size":16}}}'
)
LABELS = {"project": "moon-base", "shot": "sh010", "artist.name": "Zoë O'Neil: v2 (final)"}


def labelled(labels: Any) -> dict[str, Any]:
    return {**copy.deepcopy(SMALL), "labels": labels}


def pointers(doc: dict[str, Any]) -> list[str]:
    with pytest.raises(SceneError) as err:
        parse_scene(doc)
    return [e.pointer for e in err.value.errors]


def test_labels_default_to_none() -> None:
    assert parse_scene(SMALL).labels == {}


def test_labels_are_kept() -> None:
    assert parse_scene(labelled(LABELS)).labels == LABELS
    sixteen = {f"k{i}": "v" for i in range(MAX_LABELS)}
    assert parse_scene(labelled(sixteen)).labels == sixteen
    assert parse_scene(labelled({"a" * 32: "x" * 64, "e": ""})).labels["e"] == ""


def test_seventeen_labels_are_refused_at_labels() -> None:
    assert pointers(labelled({f"k{i}": "v" for i in range(MAX_LABELS + 1)})) == ["/labels"]


@pytest.mark.parametrize(
    "key",
    ["Project", "a" * 33, "", "-a", "a b", "a:b", "a/b", "é", "a\x00", "a\u200f"],
)
def test_a_bad_key_is_refused_at_its_pointer(key: str) -> None:
    ptr = "/labels/" + key.replace("~", "~0").replace("/", "~1")
    assert pointers(labelled({"ok": "v", key: "v"})) == [ptr]


@pytest.mark.parametrize(
    "value",
    ["x" * 65, "a\x00b", "a\nb", "a\tb", "a\u200fb", "\u202eevil", "a\u2066b", "a\x85b", "\ufeff"],
)
def test_a_bad_value_is_refused_at_its_pointer(value: str) -> None:
    assert pointers(labelled({"ok": "v", "k": value})) == ["/labels/k"]


def test_labels_must_be_strings() -> None:
    assert pointers(labelled({"k": 1})) == ["/labels/k"]
    assert pointers(labelled(["k", "v"])) == ["/labels"]


def test_canonical_without_labels_is_unchanged() -> None:
    assert canonical(parse_scene(SMALL)) == SMALL_CANONICAL
    assert canonical(parse_scene(labelled({}))) == SMALL_CANONICAL
    assert render_canonical(parse_scene(SMALL)) == SMALL_CANONICAL


def test_render_canonical_ignores_labels() -> None:
    scene = parse_scene(labelled(LABELS))
    assert render_canonical(scene) == SMALL_CANONICAL
    assert render_canonical(scene) == render_canonical(parse_scene(labelled({"other": "x"})))
    assert canonical(scene) != SMALL_CANONICAL
    assert json.loads(canonical(scene))["labels"] == LABELS


def test_canonical_round_trip_with_labels() -> None:
    scene = parse_scene(labelled(LABELS))
    text = canonical(scene)
    again = parse_scene_json(text)
    assert again == scene
    assert again.labels == LABELS
    assert canonical(again) == text


@settings(max_examples=60, deadline=None)
@given(
    st.dictionaries(
        st.from_regex(LABEL_KEY_PATTERN, fullmatch=True),
        st.from_regex(LABEL_VALUE_PATTERN, fullmatch=True),
        max_size=MAX_LABELS,
    )
)
def test_any_labels_the_schema_allows_round_trip(labels: dict[str, str]) -> None:
    scene = parse_scene(labelled(labels))
    again = parse_scene_json(canonical(scene))
    assert again == scene and again.labels == labels
    assert render_canonical(again) == SMALL_CANONICAL


def test_the_schema_states_the_bounds() -> None:
    schema = scene_json_schema()["properties"]["labels"]
    assert schema["type"] == "object"
    assert schema["maxProperties"] == MAX_LABELS
    assert schema["propertyNames"] == {"maxLength": 32, "pattern": LABEL_KEY_PATTERN}
    assert schema["additionalProperties"]["pattern"] == LABEL_VALUE_PATTERN
    assert schema["additionalProperties"]["maxLength"] == 64
    assert "patternProperties" not in schema
    assert "labels" not in scene_json_schema().get("required", [])
    # the value pattern is the rule validation applies
    for value in ["plain", "x" * 64, "x" * 65, "a\x00", "a\u200e", "Zoë"]:
        ok = re.fullmatch(LABEL_VALUE_PATTERN, value) is not None
        assert ok == (not _refused(labelled({"k": value}))), repr(value)


def _refused(doc: dict[str, Any]) -> bool:
    try:
        parse_scene(doc)
    except SceneError:
        return True
    return False
