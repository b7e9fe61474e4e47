"""Sweep records beside the results: saved, loaded, expired; a sweep's state from its cells'."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from schemas.jobs import JobStatus
from service.core.errors import ProblemError
from service.files.results import ResultStore
from service.jobs import sweeps


def test_records_expire_with_the_retention(tmp_path: Path) -> None:
    results = ResultStore(tmp_path)
    now = time.time()
    for sweep_id, age in (("old", 7200.0), ("new", 10.0)):
        sweeps.save(results, {"id": sweep_id, "created_at": now - age, "columns": 1, "cells": []})
    assert sweeps.load(results, "new")["id"] == "new"
    assert sweeps.expire(results, now - 3600) == ["old"]
    with pytest.raises(ProblemError) as gone:
        sweeps.load(results, "old")
    assert gone.value.status == 404
    assert sweeps.load(results, "new")["created_at"] == pytest.approx(now - 10.0)
    assert sweeps.expire(ResultStore(tmp_path / "empty"), now) == []


def test_a_sweeps_state_comes_from_its_cells() -> None:
    s = JobStatus
    assert sweeps.aggregate([s.succeeded, s.succeeded]) == "succeeded"
    assert sweeps.aggregate([s.succeeded, s.failed]) == "failed"
    assert sweeps.aggregate([s.succeeded, s.queued]) == "running"
    assert sweeps.aggregate([s.queued, s.queued]) == "queued"
    assert sweeps.aggregate([s.running, s.queued]) == "running"
    assert sweeps.aggregate([s.succeeded, None]) == "expired"
