"""``mesh.uvs: "generate"`` before any work: the service's check decodes the file but leaves
the unwrapping (seconds on a big scan) to the worker; bad bytes are still 422 at /mesh/data."""

from __future__ import annotations

import base64
from typing import Any

import pytest

import renderer.unwrap
from renderer.inputs import check_inputs, load_inputs
from schemas import SceneError, parse_scene

OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"


def scene(data: bytes, **mesh: Any) -> dict[str, Any]:
    return {
        "mesh": {"data": base64.b64encode(data).decode(), "format": "obj", **mesh},
        "textures": {"c": {"builtin": "checker", "size": 8}},
        "layers": [{"effect": "projector", "texture": "c", "eye": [0, 0, 3], "target": [0, 0, 0]}],
        "output": {"bake": [{"layer": 0, "size": 16}]},
    }


def test_the_check_does_not_unwrap(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*_: Any) -> Any:
        raise AssertionError("check_inputs unwrapped the mesh")

    monkeypatch.setattr(renderer.unwrap, "unwrap", refuse)
    check_inputs(parse_scene(scene(OBJ, uvs="generate")))
    with pytest.raises(SceneError) as info:
        check_inputs(parse_scene(scene(OBJ)))
    assert [e.pointer for e in info.value.errors] == ["/mesh/uvs"]
    with pytest.raises(SceneError) as info:
        check_inputs(parse_scene(scene(b"v 0 0 0\nf 1 2", uvs="generate")))
    assert [e.pointer for e in info.value.errors] == ["/mesh/data"]


def test_loading_unwraps_once() -> None:
    inputs = load_inputs(parse_scene(scene(OBJ, uvs="generate")))
    mesh = inputs.mesh
    assert mesh.uvs is not None and mesh.uvs_generated
    assert len(mesh.positions) >= 4 and mesh.uvs.min() >= 0 and mesh.uvs.max() <= 1
    again = load_inputs(parse_scene(scene(OBJ, uvs="generate"))).mesh
    assert again is mesh  # the process's mesh cache holds the unwrapped mesh
