"""The process keeps the BVH of a mesh under a model matrix between jobs (renderer.raycast
``RAY_SCENES``): a job of the same mesh and model casts into the one an earlier job built,
any other builds its own, and the occlusion it finds is the one a cold build finds."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from renderer import raycast
from renderer.cache import LRU
from renderer.effects.projector import occluded
from renderer.inputs import load_inputs
from schemas import parse_scene


def doc(**change: Any) -> dict[str, Any]:
    layer = {
        "effect": "projector", "texture": "t", "eye": [2.2, 0.6, 0.8], "target": [0, 0, 0],
        "occlusion": {"mode": "depth", "resolution": 64}, **change.pop("layer", {}),
    }  # fmt: skip
    return {
        "mesh": {"builtin": "torus", "subdivisions": 5},
        "model": {"rotate_deg": [70, 0, 0]},
        "camera": {"eye": [0, 1.2, 3.2], "target": [0, 0, 0]},
        "textures": {"t": {"builtin": "checker", "size": 8}},
        "layers": [layer],
        "output": {"width": 8, "height": 8},
        **change,
    }


CHANGES: dict[str, dict[str, Any]] = {"mesh": {"mesh": {"builtin": "torus", "subdivisions": 6}},
           "model": {"model": {"rotate_deg": [60, 0, 0]}}}  # fmt: skip
KEEPS: dict[str, dict[str, Any]] = {"camera": {"camera": {"eye": [1, 1, 3], "target": [0, 0, 0]}},
         "projector": {"layer": {"eye": [2.0, 1.0, 0.5]}}}  # fmt: skip


def hidden(scene_doc: dict[str, Any]) -> tuple[Any, np.ndarray]:
    scene = parse_scene(scene_doc)
    env = load_inputs(scene).env
    mask = occluded(scene.layers[0], env, env.centred)  # type: ignore[arg-type]
    return raycast.scene_of(env), mask


@pytest.mark.parametrize(
    ("changed", "kept"),
    list(itertools.product(
        [c for k in range(3) for c in itertools.combinations(CHANGES, k)],
        [c for k in range(3) for c in itertools.combinations(KEEPS, k)],
    )),
    ids=lambda names: "+".join(names) or "-",
)  # fmt: skip
def test_a_later_job_casts_into_the_kept_bvh_iff_mesh_and_model_agree(
    changed: tuple[str, ...], kept: tuple[str, ...], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(raycast, "RAY_SCENES", LRU(1 << 30, raycast._nbytes))
    first, _ = hidden(doc())
    change: dict[str, Any] = {}
    for name in (*changed, *kept):
        for key, value in {**CHANGES, **KEEPS}[name].items():
            change[key] = {**change.get(key, {}), **value} if key == "layer" else value
    later, mask = hidden(doc(**change))
    assert (later is first) == (not changed)
    raycast.RAY_SCENES.clear()
    cold, cold_mask = hidden(doc(**change))
    assert cold is not later and np.array_equal(mask, cold_mask) and mask.any() and not mask.all()
