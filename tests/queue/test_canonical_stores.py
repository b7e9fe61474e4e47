"""The canonical scene through each back-end's job store (DESIGN §11): what the API stores
is what a worker reads back, byte for byte, and it parses to the scene the API validated —
``parse(canonical(parse(x))) == parse(x)`` on SQLite and on Redis, over scenes drawn from
the published JSON Schema."""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings

from schemas import SceneError, canonical, parse_scene, parse_scene_json
from service.backend.protocols import Store
from tests.queue.conftest import job_store
from tests.scenes import LAYERS, full
from tests.unit.test_canonical import SMALL, plain, scenes_from_schema


@pytest.fixture(scope="module", params=["sqlite", "redis"])
def store(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Store]:
    with job_store(request.param, tmp_path_factory.mktemp(request.param)) as store:
        yield store


def stored_round_trip(store: Store, doc: Any) -> bool:
    try:
        scene = parse_scene(doc, SMALL)
    except SceneError:
        return False
    text = canonical(scene)
    row, _ = store.create(
        kind="job",
        scene=text,
        body_hash=hashlib.sha256(text.encode()).hexdigest(),
        frames_total=len(scene.times()),
        formats=list(scene.output.formats),
        texcoords=scene.output.texcoords,
    )
    back = store.get(row.id)
    assert back is not None and back.scene == text
    again = parse_scene_json(back.scene, SMALL)
    assert plain(again) == plain(scene)
    store.delete(row.id)
    return True


def test_every_effect_with_every_option_through_the_store(store: Store) -> None:
    for effect in LAYERS:
        doc = full(effect)
        doc["mesh"] = {"builtin": "sphere", "subdivisions": 2}
        doc["output"] = {**doc["output"], "width": 16, "height": 16}
        assert stored_round_trip(store, doc), effect


def test_drawn_scenes_through_the_store(store: Store, tmp_path: Path) -> None:
    valid: list[bool] = []

    @settings(
        max_examples=80,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )
    @given(scenes_from_schema())
    def run(doc: Any) -> None:
        valid.append(stored_round_trip(store, doc))

    run()
    assert sum(valid) >= 5, f"only {sum(valid)} of {len(valid)} drawn scenes were valid"
