"""Bad input: each invalid scene is rejected with the right JSON pointer and a message."""

from __future__ import annotations

import base64
import copy
import io
import json
from typing import Any

import numpy as np
import pytest

from renderer.inputs import load_inputs
from schemas import Limits, SceneError, parse_scene, parse_scene_json

TRI = {
    "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
    "indices": [[0, 1, 2]],
    "uvs": [[0, 0], [1, 0], [0, 1]],
}
GOOD: dict[str, Any] = {
    "mesh": TRI,
    "textures": {"c": {"builtin": "checker", "size": 16}},
    "layers": [
        {"effect": "matrix", "texture": "c"},
        {"effect": "projector", "texture": "c", "eye": [0, 0, 3], "target": [0, 0, 0]},
        {"effect": "sphere_map", "texture": "c"},
    ],
}


FACES6 = dict.fromkeys(("px", "nx", "py", "ny", "pz", "nz"), "c")
CUBE = {"cube_faces": FACES6}
ENV: dict[str, Any] = {
    **GOOD,
    "textures": {
        "c": {"builtin": "checker", "size": 16},
        "env": CUBE,
        "conv": {"convert": "env", "from": "cube", "to": "equirect", "size": 8},
    },
    "layers": [
        {"effect": "environment", "texture": "env", "mapping": "cube"},
        {"effect": "environment", "texture": "conv", "mapping": "equirect"},
    ],
}


def with_(path: str, value: Any, base: dict[str, Any] | None = None) -> dict[str, Any]:
    doc = copy.deepcopy(base or GOOD)
    *parents, last = path.strip("/").split("/")
    node: Any = doc
    for p in parents:
        node = node[int(p)] if isinstance(node, list) else node[p]
    if value is DELETE:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return doc


DELETE = object()


def png_b64(w: int, h: int) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.zeros((h, w, 3), np.uint8)).save(buf, format="PNG")
    return base64.b64encode(buf.getvalue()).decode()


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


CASES: list[tuple[str, dict[str, Any], str]] = [
    ("nan position", with_("/mesh/positions/1/0", float("nan")), "/mesh/positions/1/0"),
    ("inf position", with_("/mesh/positions/2/2", float("inf")), "/mesh/positions/2/2"),
    ("short row", with_("/mesh/positions/1", [1, 0]), "/mesh/positions/1"),
    ("string in array", with_("/mesh/positions/0/1", "x"), "/mesh/positions/0/1"),
    ("index out of range", with_("/mesh/indices/0/2", 3), "/mesh/indices/0/2"),
    ("negative index", with_("/mesh/indices/0/0", -1), "/mesh/indices/0/0"),
    ("huge index", with_("/mesh/indices/0/1", 67420028569768630943744), "/mesh/indices/0/1"),
    ("huge float index", with_("/mesh/indices/0/1", 6.7e22), "/mesh/indices/0/1"),
    ("int beyond float64", with_("/mesh/positions/1/0", 10**400), "/mesh/positions/1/0"),
    ("uv count", with_("/mesh/uvs", [[0, 0]]), "/mesh/uvs"),
    ("normal count", with_("/mesh/normals", [[0, 0, 1]]), "/mesh/normals"),
    ("no vertices", with_("/mesh/positions", []), "/mesh/positions"),
    ("uvs missing but read", with_("/mesh/uvs", DELETE), "/mesh/uvs"),
    ("unknown mesh kind", with_("/mesh", {"vertices": []}), "/mesh"),
    ("unknown builtin", with_("/mesh", {"builtin": "teapot"}), "/mesh/builtin"),
    ("undefined texture", with_("/layers/0/texture", "nope"), "/layers/0/texture"),
    ("unknown effect", with_("/layers/1/effect", "decal"), "/layers/1/effect"),
    ("unknown field", with_("/layers/2/colour", 1), "/layers/2/colour"),
    ("unknown top field", with_("/shaders", "x"), "/shaders"),
    ("near not positive", with_("/layers/1/near", 0), "/layers/1/near"),
    ("far below near", with_("/layers/1/far", 0.01), "/layers/1/far"),
    ("fov 180", with_("/layers/1/fov_y_deg", 180), "/layers/1/fov_y_deg"),
    ("projector eye = target", with_("/layers/1/target", [0, 0, 3]), "/layers/1/target"),
    ("up parallel", with_("/layers/1/up", [0, 0, -1]), "/layers/1/up"),
    ("camera far", with_("/camera", {"near": 1, "far": 1}), "/camera/far"),
    ("zero output", with_("/output", {"width": 0}), "/output/width"),
    ("oversize output", with_("/output", {"height": 5000}), "/output/height"),
    ("bad format", with_("/output", {"formats": ["bmp"]}), "/output/formats/0"),
    (
        "non-affine matrix",
        with_("/layers/0/matrix", [[1, 0, 0], [0, 1, 0], [1, 0, 1]]),
        "/layers/0/matrix/2",
    ),
    (
        "matrix with offset",
        with_(
            "/layers/0",
            {
                "effect": "matrix",
                "texture": "c",
                "offset": [1, 0],
                "matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            },
        ),
        "/layers/0/offset",
    ),
    (
        "non-affine model",
        with_("/model", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]),
        "/model/3",
    ),
    ("too many frames", with_("/frames", {"count": 1001}), "/frames/count"),
    ("empty times", with_("/frames", {"times": []}), "/frames/times"),
    ("nan time", with_("/frames", {"times": [0, float("nan")]}), "/frames/times/1"),
    ("negative fps", with_("/frames", {"count": 2, "fps": -1}), "/frames/fps"),
    ("too many layers", with_("/layers", [GOOD["layers"][0]] * 9), "/layers"),
    ("bad base64", with_("/textures/c", {"data": "@@@@"}), "/textures/c/data"),
    (
        "oversize texture",
        with_("/textures/c", {"builtin": "checker", "size": 10000}),
        "/textures/c/size",
    ),
    ("strength negative", with_("/layers/0/strength", -1), "/layers/0/strength"),
    ("bad quality", with_("/quality", "ultra"), "/quality"),
    ("bad msaa", with_("/quality", {"msaa": 3}), "/quality/msaa"),
    ("bad supersample", with_("/quality", {"supersample": 3}), "/quality/supersample"),
    ("bad anisotropy", with_("/quality", {"anisotropy": 0}), "/quality/anisotropy"),
    ("bad stage", with_("/quality", {"texgen_stage": "geometry"}), "/quality/texgen_stage"),
    ("bad divide", with_("/quality", {"projective_divide": "never"}), "/quality/projective_divide"),
    ("bad filter knob", with_("/quality", {"filter": "cubic"}), "/quality/filter"),
    (
        "supersampled side over the limit",
        with_("/quality", {"supersample": 4, "msaa": 0}, with_("/output", {"width": 4096})),
        "/quality/supersample",
    ),
    (
        "bad accuracy samples",
        with_("/report", {"accuracy": True, "accuracy_samples": 0}),
        "/report/accuracy_samples",
    ),
    ("unknown report field", with_("/report", {"accuracy": True, "pixels": 3}), "/report/pixels"),
    ("bad background", with_("/output", {"background": [0, 0, 0]}), "/output/background/3"),
    (
        "bad model row",
        with_("/model", [[1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
        "/model/0/3",
    ),
    ("bool as number", with_("/mesh/positions/0/0", True), "/mesh/positions/0/0"),
    (
        "environment mapping unknown",
        with_("/layers/2", {"effect": "environment", "texture": "c", "mapping": "octahedral"}),
        "/layers/2/mapping",
    ),
    (
        "cube layer on a 2D image",
        with_("/layers/2", {"effect": "environment", "texture": "c", "mapping": "cube"}),
        "/layers/2/texture",
    ),
    (
        "2D layer on a cube map",
        with_("/layers/0/texture", "env", with_("/textures/env", CUBE)),
        "/layers/0/texture",
    ),
    (
        "cube face not defined",
        with_("/textures/env", {"cube_faces": {**FACES6, "ny": "missing"}}),
        "/textures/env/cube_faces/ny",
    ),
    (
        "cube face is a conversion",
        with_("/textures/env", {"cube_faces": {**FACES6, "pz": "conv"}}, ENV),
        "/textures/env/cube_faces/pz",
    ),
    (
        "conversion of nothing",
        with_("/textures/conv", {"convert": "nope", "from": "equirect", "to": "cube"}, ENV),
        "/textures/conv/convert",
    ),
    (
        "conversion of a conversion",
        with_("/textures/x", {"convert": "conv", "from": "cube", "to": "sphere"}, ENV),
        "/textures/x/convert",
    ),
    (
        "conversion from the wrong layout",
        with_("/textures/conv", {"convert": "env", "from": "equirect", "to": "sphere"}, ENV),
        "/textures/conv/from",
    ),
    (
        "conversion to an unknown layout",
        with_("/textures/conv", {"convert": "c", "from": "equirect", "to": "octahedral"}, ENV),
        "/textures/conv/to",
    ),
    (
        "conversion too wide",
        with_(
            "/textures/conv",
            {"convert": "c", "from": "equirect", "to": "equirect", "size": 5000},
            ENV,
        ),
        "/textures/conv/size",
    ),
    (
        "bake of a layer that does not exist",
        with_("/output", {"bake": [{"layer": 3}]}),
        "/output/bake/0/layer",
    ),
    (
        "bake of one layer twice",
        with_("/output", {"bake": [{"layer": 1}, {"layer": 1, "format": "exr"}]}),
        "/output/bake/1/layer",
    ),
    (
        "bake of an unknown format",
        with_("/output", {"bake": [{"layer": 1, "format": "jpg"}]}),
        "/output/bake/0/format",
    ),
    (
        "bake too large",
        with_("/output", {"bake": [{"layer": 1, "size": [64, 5000]}]}),
        "/output/bake/0/size/1",
    ),
    (
        "bake padding out of range",
        with_("/output", {"bake": [{"layer": 1, "padding": 65}]}),
        "/output/bake/0/padding",
    ),
    (
        "bake of an inline mesh without uvs",
        with_(
            "/mesh",
            {"positions": TRI["positions"]},
            with_("/output", {"bake": [{"layer": 0}]}, with_("/layers", [GOOD["layers"][1]])),
        ),
        "/mesh/uvs",
    ),
    (
        "uvs neither rows nor 'generate'",
        with_("/mesh/uvs", "make"),
        "/mesh/uvs",
    ),
]


@pytest.mark.parametrize(("name", "doc", "pointer"), CASES, ids=[c[0] for c in CASES])
def test_invalid_scene_names_its_pointer(name: str, doc: dict[str, Any], pointer: str) -> None:
    with pytest.raises(SceneError) as info:
        parse_scene(doc)
    pointers = [e.pointer for e in info.value.errors]
    assert pointer in pointers, f"{name}: got {info.value}"
    assert all(e.message for e in info.value.errors)


def test_there_are_at_least_25_cases() -> None:
    assert len(CASES) >= 25


def test_environment_scene_parses_and_round_trips() -> None:
    from schemas import canonical

    scene = parse_scene(ENV)
    assert scene.textures["conv"].from_ == "cube"  # type: ignore[union-attr]
    again = parse_scene_json(canonical(scene))
    assert canonical(again) == canonical(scene) and '"from":"cube"' in canonical(scene)


def test_good_scene_parses() -> None:
    scene = parse_scene(GOOD)
    assert len(scene.layers) == 3


def test_nan_literal_in_json_text() -> None:
    text = json.dumps(GOOD).replace('"size": 16', '"size": 16, "linear": NaN')
    with pytest.raises(SceneError) as info:
        parse_scene_json(text)
    assert info.value.errors[0].pointer == "/textures/c/linear"
    with pytest.raises(SceneError) as info:
        parse_scene_json(json.dumps(GOOD).replace("[0, 0, 3]", "[0, 0, Infinity]"))
    assert info.value.errors[0].pointer == "/layers/1/eye/2"


def test_not_json() -> None:
    with pytest.raises(SceneError, match="not valid JSON"):
        parse_scene_json("{mesh:")


def test_limits_are_configurable() -> None:
    with pytest.raises(SceneError) as info:
        parse_scene(GOOD, Limits(vertices=2))
    assert info.value.errors[0].pointer == "/mesh/positions"


# -- errors found while loading (after validation, before any GL work) ---------------------

LOAD_CASES: list[tuple[str, dict[str, Any], str]] = [
    (
        "corrupt png",
        with_("/textures/c", {"data": b64(b"\x89PNG\r\n\x1a\n" + b"garbage" * 20)}),
        "/textures/c/data",
    ),
    ("truncated png", with_("/textures/c", {"data": png_b64(8, 8)[:60]}), "/textures/c/data"),
    ("not an image", with_("/textures/c", {"data": b64(b"hello world")}), "/textures/c/data"),
    (
        "png over the texture limit",
        with_("/textures/c", {"data": png_b64(40, 2)}),
        "/textures/c/data",
    ),
    (
        "truncated obj",
        with_("/mesh", {"data": b64(b"v 0 0 0\nv 1 0 0\nf 1 2"), "format": "obj"}),
        "/mesh/data",
    ),
    (
        "obj without faces",
        with_("/mesh", {"data": b64(b"v 0 0 0\n"), "format": "obj"}),
        "/mesh/data",
    ),
    (
        "garbage glb",
        with_("/mesh", {"data": b64(b"glTF" + b"\x00" * 40), "format": "glb"}),
        "/mesh/data",
    ),
    (
        "cube faces of two sizes",
        with_(
            "/textures/big",
            {"builtin": "checker", "size": 8},
            with_("/textures/env", {"cube_faces": {**FACES6, "nz": "big"}}, ENV),
        ),
        "/textures/env/cube_faces/nz",
    ),
    (
        "obj without uvs read by a matrix layer",
        with_("/mesh", {"data": b64(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "format": "obj"}),
        "/mesh/uvs",
    ),
    (
        "obj without uvs baked",
        with_(
            "/mesh",
            {"data": b64(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "format": "obj"},
            with_("/output", {"bake": [{"layer": 0}]}, with_("/layers", [GOOD["layers"][1]])),
        ),
        "/mesh/uvs",
    ),
]


@pytest.mark.parametrize(("name", "doc", "pointer"), LOAD_CASES, ids=[c[0] for c in LOAD_CASES])
def test_invalid_files_name_their_pointer(name: str, doc: dict[str, Any], pointer: str) -> None:
    limits = Limits(texture_side=32)
    with pytest.raises(SceneError) as info:
        load_inputs(parse_scene(doc, limits), limits)
    assert [e.pointer for e in info.value.errors] == [pointer], str(info.value)
