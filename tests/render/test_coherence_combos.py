"""A valid scene always renders (DESIGN §24): generated combinations of the effect variants,
not hand-picked ones. Every ordered pair of variants and a seeded sample of triples, each at
MSAA 0 and 4 (the texgen stage alternating, seeded), on a static view: the default path
(``frame_coherence: auto``, re-shaded) and the forward path (``off``) both succeed, the
re-shade never falls back, and they agree — frames within PSNR 60 dB, the QA mask and the
exported coordinates identical (``tests.render.test_coherence.agree``).

A pair in which no layer animates would have one distinct frame time, and so no re-shade:
it gets the test's scrolling layer as a third, so that every pair is drawn both ways."""

from __future__ import annotations

import itertools
import random
from pathlib import Path
from typing import Any

import pytest

from tests.render.test_coherence import PROJECTOR, PSNR_MIN, SCROLL, agree, scene_doc
from tests.render.test_environment import env_textures

VARIANTS: dict[str, dict[str, Any]] = {
    "matrix_uv_scroll": {
        "effect": "matrix", "texture": "grid", "scroll_per_s": [0.2, 0.1],
        "rotate_deg_per_s": 12, "combine": "replace",
    },
    "matrix_position_object": {
        "effect": "matrix", "texture": "checker", "source": "position_object",
        "scale": [0.5, 0.5],
    },
    "matrix_position_eye": {
        "effect": "matrix", "texture": "grid", "source": "position_eye", "rotate_deg": 20,
        "rotate_deg_per_s": 15, "combine": "add", "strength": 0.5,
    },
    "matrix_normal_object": {
        "effect": "matrix", "texture": "grid", "source": "normal_object", "address": "mirror",
        "matrix": [[0.5, 0.1, 0.2], [0.0, 0.5, 0.1], [0.0, 0.0, 1.0]], "combine": "mix",
        "strength": 0.7,
    },
    "matrix_normal_eye": {
        "effect": "matrix", "texture": "checker", "source": "normal_eye",
        "scroll_per_s": [0.1, 0.0], "filter": "nearest",
    },
    "projector_occlusion": PROJECTOR,
    "projector_ortho_lighting": {
        **PROJECTOR, "projection": "orthographic", "backface": "lighting", "occlusion": "none",
        "falloff": "none", "edge_softness": 0.0, "combine": "modulate", "strength": 0.8,
    },
    "projector_unlit_inverse_square": {
        **PROJECTOR, "backface": "none", "occlusion": "none", "address": "edge",
        "falloff": {"mode": "inverse_square", "range": 2.0}, "depth_clip": True,
        "combine": "mix", "filter": "linear",
    },
    "projector_occlusion_nearest": {
        **PROJECTOR, "occlusion": {"mode": "depth", "resolution": 32, "filter": "nearest"},
        "falloff": "none", "combine": "replace",
    },
    "sphere_map_normal": {"effect": "sphere_map", "texture": "grid", "mode": "normal"},
    "sphere_map_reflection": {
        "effect": "sphere_map", "texture": "checker", "combine": "add", "strength": 0.5,
    },
    "environment_equirect": {
        "effect": "environment", "texture": "env_equirect", "combine": "mix",
        "rotate_y_deg": 30,
    },
    "environment_cube": {"effect": "environment", "texture": "env_cube", "mapping": "cube"},
    "environment_dual_paraboloid": {
        "effect": "environment", "texture": "env_dual_paraboloid",
        "mapping": "dual_paraboloid", "combine": "add", "strength": 0.4,
    },
    "environment_normal": {
        "effect": "environment", "texture": "env_equirect", "vector": "normal",
        "combine": "replace",
    },
}  # fmt: skip
for _layer in VARIANTS.values():
    if _layer["effect"] == "environment":
        _layer.setdefault("mapping", "equirect")
MSAA = (0, 4)
PAIRS = list(itertools.product(sorted(VARIANTS), repeat=2))
TRIPLES = random.Random(24).sample(list(itertools.product(sorted(VARIANTS), repeat=3)), 24)


def environment(mapping: str) -> dict[str, Any]:
    """The test's environment as ``env_{mapping}`` (a cube's faces named apart too)."""
    renamed: dict[str, Any] = {}
    for name, texture in env_textures(mapping, 16).items():
        if name == "env" and "cube_faces" in texture:
            faces = {k: f"{mapping}_{v}" for k, v in texture["cube_faces"].items()}
            renamed[f"env_{mapping}"] = {"cube_faces": faces}
        else:
            renamed[f"env_{mapping}" if name == "env" else f"{mapping}_{name}"] = texture
    return renamed


def animates(layer: dict[str, Any]) -> bool:
    return any(layer.get(k) not in (None, 0, [0, 0]) for k in ("scroll_per_s", "rotate_deg_per_s"))


def case(names: tuple[str, ...], msaa: int) -> dict[str, Any]:
    """The scene of one combination: its layers in order (and the scrolling layer where none
    animates), MSAA ``msaa``, the texgen stage drawn from a seed of the combination."""
    layers = [dict(VARIANTS[n]) for n in names]
    if not any(animates(lay) for lay in layers):
        layers.append(SCROLL)
    stage = random.Random(f"{names}{msaa}").choice(["vertex", "fragment"])
    doc = scene_doc([SCROLL], msaa=msaa, texgen_stage=stage)
    doc["layers"] = layers
    for mapping in sorted({lay["mapping"] for lay in layers if lay["effect"] == "environment"}):
        doc["textures"].update(environment(mapping))
    return doc


def check(names: tuple[str, ...], msaa: int, tmp_path: Path) -> None:
    for k, db in enumerate(agree(case(names, msaa), tmp_path)):
        assert db >= PSNR_MIN, f"{names} msaa {msaa}, frame {k}: {db:.1f} dB"


@pytest.mark.gl
@pytest.mark.parametrize("msaa", MSAA)
@pytest.mark.parametrize("names", PAIRS, ids=["+".join(p) for p in PAIRS])
def test_every_ordered_pair(names: tuple[str, ...], msaa: int, tmp_path: Path) -> None:
    check(names, msaa, tmp_path)


@pytest.mark.gl
@pytest.mark.parametrize("msaa", MSAA)
@pytest.mark.parametrize("names", TRIPLES, ids=["+".join(p) for p in TRIPLES])
def test_a_sample_of_triples(names: tuple[str, ...], msaa: int, tmp_path: Path) -> None:
    check(names, msaa, tmp_path)
