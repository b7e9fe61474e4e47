"""A key given twice in one JSON object is refused (issue 22), at the JSON pointer of the
second one, in a scene body and a sweep request alike; a body without one reads as before."""

from __future__ import annotations

import json
from typing import Any

import pytest

from schemas import SceneError, canonical, parse_scene, parse_scene_json
from schemas.strict_json import check_unique_keys, loads
from schemas.sweeps import parse_sweep_json

LAYER = '{"effect": "matrix", "texture": "c"}'
GOOD = (
    '{"mesh": {"builtin": "cube"}, "textures": {"c": {"builtin": "checker", "size": 16}},'
    ' "layers": [' + LAYER + "]}"
)


def error(text: str | bytes) -> tuple[str, str]:
    with pytest.raises(SceneError) as err:
        parse_scene_json(text)
    (only,) = err.value.errors
    return only.pointer, only.message


@pytest.mark.parametrize(
    ("text", "ptr"),
    [
        pytest.param(GOOD[:-1] + ', "mesh": {"builtin": "sphere"}}', "/mesh", id="top level"),
        pytest.param(
            GOOD.replace(LAYER, '{"effect": "matrix", "texture": "c", "effect": "projector"}'),
            "/layers/0/effect",
            id="in a layer",
        ),
        pytest.param(
            GOOD.replace(LAYER, LAYER + ', {"effect": "matrix", "texture": "c", "texture": "c"}'),
            "/layers/1/texture",
            id="in an array element",
        ),
        pytest.param(
            GOOD.replace('"size": 16}', '"size": 16, "size": 16}'),
            "/textures/c/size",
            id="same value twice",
        ),
        pytest.param(
            GOOD.replace('"c": {"builtin"', '"c": {}, "\\u0063": {"builtin"'),
            "/textures/c",
            id="the same key escaped",
        ),
        pytest.param(
            GOOD.replace('"builtin": "cube"', '"builtin": "cube", "a/b~": 1, "a/b~": 2'),
            "/mesh/a~1b~0",
            id="pointer escaped",
        ),
    ],
)
def test_a_duplicate_key_is_refused_at_its_pointer(text: str, ptr: str) -> None:
    json.loads(text)  # valid JSON, which Python's json reads with the last key winning
    key = ptr.rsplit("/", 1)[-1].replace("~1", "/").replace("~0", "~")
    assert error(text) == (
        ptr,
        f"duplicate key {json.dumps(key)}: a key may appear once per object",
    )


def test_the_first_duplicate_in_document_order_is_named() -> None:
    inner_first = '{"a": {"x": 1, "x": 2}, "a": 3}'
    outer_first = '{"a": 1, "a": {"x": 1, "x": 2}}'
    for text, ptr in ((inner_first, "/a/x"), (outer_first, "/a")):
        with pytest.raises(SceneError) as err:
            check_unique_keys(text)
        assert err.value.errors[0].pointer == ptr


def test_bytes_are_read_as_text_is() -> None:
    text = GOOD[:-1] + ', "layers": []}'
    assert error(text.encode()) == error(text)


def test_a_body_without_duplicates_reads_as_before() -> None:
    check_unique_keys(GOOD)
    check_unique_keys(GOOD.encode())
    assert canonical(parse_scene_json(GOOD)) == canonical(parse_scene(json.loads(GOOD)))
    # the same key in different objects is not a duplicate
    assert loads('[{"a": 1}, {"a": 2}, {"b": {"a": 3}}]') == [{"a": 1}, {"a": 2}, {"b": {"a": 3}}]


def test_nan_and_bad_json_are_left_to_validation() -> None:
    """NaN is rejected later, with its pointer; text that is not JSON is reported as before."""
    nan = GOOD.replace('"builtin": "cube"}', '"builtin": "cube"}, "base_color": [NaN, 1, 1, 1]')
    check_unique_keys(nan)
    assert error(nan)[0] == "/base_color/0"
    check_unique_keys("{not json")
    check_unique_keys(b"\xff\xfe{")
    assert error("{not json")[0] == ""
    assert error("{not json")[1].startswith("not valid JSON")


def test_an_integer_too_long_for_int_is_still_checked() -> None:
    big = "1" * 5000  # past sys.get_int_max_str_digits(): int() refuses it
    with pytest.raises(SceneError) as err:
        check_unique_keys('{"a": ' + big + ', "a": 1}')
    assert err.value.errors[0].pointer == "/a"
    check_unique_keys('{"a": ' + big + "}")


def test_loads_refuses_duplicates_and_bad_json() -> None:
    assert loads('{"a": [1, {"b": 2}]}') == {"a": [1, {"b": 2}]}
    with pytest.raises(SceneError) as err:
        loads('{"a": [1, {"b": 2, "b": 3}]}')
    assert err.value.errors[0].pointer == "/a/1/b"
    with pytest.raises(SceneError) as err:
        loads("{")
    assert err.value.errors[0].pointer == ""
    assert err.value.errors[0].message.startswith("not valid JSON")


def test_a_sweep_request_refuses_duplicates_in_its_scene_and_itself() -> None:
    vary = '"vary": [{"pointer": "/layers/0/rotate_deg", "values": [0, 90]}]'
    good = '{"scene": ' + GOOD + ", " + vary + "}"
    parse_sweep_json(good)
    cases: list[tuple[str, Any]] = [
        (good.replace(LAYER, LAYER[:-1] + ', "texture": "c"}'), "/scene/layers/0/texture"),
        (good[:-1] + ", " + vary + "}", "/vary"),
        (good.replace('"values"', '"pointer": "/base_color", "values"'), "/vary/0/pointer"),
    ]
    for text, ptr in cases:
        with pytest.raises(SceneError) as err:
            parse_sweep_json(text)
        assert [e.pointer for e in err.value.errors] == [ptr]
        assert "duplicate key" in err.value.errors[0].message
