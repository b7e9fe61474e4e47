"""The benchmarks' scenes stay valid: every ``bench/*.py`` that builds scenes offers them, at
small sizes and made by the builders its tables use, as ``scenes(assets)`` → ``[(name, doc,
limits)]``, and each passes ``parse_scene`` — validated from its JSON text as a request is.
A builder that rots (numpy arrays in a scene, a renamed or removed field) fails here instead
of killing the benchmark on its first case the next time someone reproduces a table."""

from __future__ import annotations

import importlib
import re
from pathlib import Path
from typing import Any

import pytest

from schemas import SceneError, parse_scene

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench"
BUILDS_SCENES = re.compile(r'"mesh": ')  # a scene document's mesh field, written out
HELPERS = {"accuracy_cases": "accuracy"}  # a module whose scenes another bench offers
NEEDS_ASSETS = {"accuracy", "environment", "occlusion", "projectors"}
OFFERING = sorted(p.stem for p in BENCH.glob("*.py") if "\ndef scenes(" in p.read_text())


def test_every_bench_that_builds_scenes_offers_them() -> None:
    builders = {p.stem for p in BENCH.glob("*.py") if BUILDS_SCENES.search(p.read_text())}
    assert builders, "no benchmark builds a scene?"
    assert sorted({HELPERS.get(b, b) for b in builders} - set(OFFERING)) == []


@pytest.mark.parametrize("name", OFFERING)
def test_bench_scenes_are_valid(name: str, request: pytest.FixtureRequest) -> None:
    assets: Any = request.getfixturevalue("assets") if name in NEEDS_ASSETS else None
    module = importlib.import_module(f"bench.{name}")
    made = module.scenes(assets)
    assert made
    bad = []
    for label, doc, limits in made:
        try:
            parse_scene(doc, limits)
        except SceneError as exc:
            bad.append(f"{label}: {exc.errors[0].pointer or '/'}: {exc.errors[0].message}")
    assert bad == []


def test_the_accuracy_front_ranks_by_time_only_beyond_the_spreads() -> None:
    from bench.accuracy_cases import Row, front

    def row(knob: str, lo: float, hi: float, rmse: float, same: str | None = None) -> Row:
        return Row("c", knob, (lo + hi) / 2, 0, 0, rmse, rmse, 0, 0, 4, lo, hi, same)

    rows = [
        row("balanced", 10, 30, 0.007),  # a wide spread: a loaded round
        row("same frame", 9, 12, 0.007, same="balanced"),  # ranked as balanced, not alone
        row("a hair closer", 20, 25, 0.0070001),  # equal to five decimals: not closer
        row("closer, slower beyond doubt", 40, 50, 0.005),
        row("faster beyond doubt", 2, 3, 0.02),
        row("worse and slower", 60, 70, 0.03),
    ]
    assert sorted(front(rows)) == [0, 1, 2, 3, 4]


def test_the_accuracy_doc_keeps_the_sections_other_benches_write(tmp_path: Path) -> None:
    """bench/accuracy.py rewrites docs/accuracy-cost.md; the sections between another
    benchmark's markers (coherence, software_anisotropy) come along, its own do not twice."""
    from bench.accuracy import kept

    doc = tmp_path / "accuracy-cost.md"
    doc.write_text(
        "# old\n<!-- occlusion: bench/occlusion.py -->\nold occlusion\n<!-- /occlusion -->\n"
        "<!-- coherence: bench/coherence.py -->\n## frame_coherence\nrows\n<!-- /coherence -->\n"
    )
    made = "# new\n<!-- occlusion: bench/occlusion.py -->\nnew\n<!-- /occlusion -->\n"
    assert kept(doc, made) == [
        "<!-- coherence: bench/coherence.py -->\n## frame_coherence\nrows\n<!-- /coherence -->"
    ]
    assert kept(tmp_path / "none.md", made) == []
