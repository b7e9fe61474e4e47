"""The result store: a local directory and an fsspec URL behave alike."""

from __future__ import annotations

from pathlib import Path

import pytest

from service.results import ResultStore


@pytest.mark.parametrize("kind", ["local", "memory"])
def test_publish_open_remove_and_duplicates(kind: str, tmp_path: Path) -> None:
    url = str(tmp_path / "results") if kind == "local" else f"memory://texgen-{tmp_path.name}"
    store = ResultStore(url)
    assert store.local == (kind == "local")
    for attempt in (1, 2):  # the second is a duplicate run of the same job
        tmp = tmp_path / f"attempt{attempt}"
        tmp.mkdir()
        (tmp / "frame_0000.png").write_bytes(b"png-bytes")
        (tmp / "report.json").write_text(f'{{"attempt": {attempt}}}')
        store.publish(tmp, "job1")
        assert not tmp.exists()
    assert store.exists("job1", "frame_0000.png")
    with store.open("job1", "frame_0000.png") as f:
        assert f.read() == b"png-bytes"
    if kind == "local":
        assert store.local_path("job1", "report.json") is not None
        assert store.local_path("job1", "missing.png") is None
        # the first run's files were kept
        with store.open("job1", "report.json") as f:
            assert f.read() == b'{"attempt": 1}'
    else:
        assert store.local_path("job1", "report.json") is None
    assert not store.exists("job1", "nope.exr")
    store.remove("job1")
    assert not store.exists("job1", "frame_0000.png")
