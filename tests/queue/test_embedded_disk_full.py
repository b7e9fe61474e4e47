"""Disk full (DESIGN §28), embedded back-end, on a real full file system: the data directory
is a 24 MiB tmpfs, mounted by the test (root; CI runs as root and sets
TEXGEN_REQUIRE_MOUNT=1, so there it fails instead of skipping).

A job whose output outgrows the disk fails with kind ``storage`` and says so, and nothing of
it is served; with the disk full, submits and uploads answer 507 with ``Retry-After`` while
GET and DELETE go on (the job store commits on its reserve); once the space is back, jobs
and uploads work again with nothing done by hand."""

from __future__ import annotations

import base64
import contextlib
import errno
import hashlib
import io
import json
import os
import sqlite3
import subprocess
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from PIL import Image

from service.files.space import RESERVE_NAME, free_bytes
from tests.api.conftest import scene
from tests.api.server import Server, wait_terminal

pytestmark = pytest.mark.gl

MB = 1 << 20
DISK_MB, RESERVE_MB, FLOOR_MB = 16, 1, 2


def noise_png(side: int = 64) -> str:
    buf = io.BytesIO()
    rng = np.random.default_rng(7)
    Image.fromarray(rng.integers(0, 256, (side, side, 3), dtype=np.uint8)).save(buf, "PNG")
    return base64.b64encode(buf.getvalue()).decode()


def big_scene() -> dict[str, object]:
    """Frames of noise that OpenEXR cannot squeeze: ≈ 1 MiB a frame, 12 MiB in all — more
    than the disk has left when it is submitted."""
    return scene(
        textures={"grid": {"data": noise_png()}},
        frames={"count": 12, "fps": 12},
        output={"width": 512, "height": 512, "formats": ["exr"], "texcoords": "none"},
    )


@contextlib.contextmanager
def tiny_disk(where: Path, size_mb: int) -> Iterator[Path]:
    where.mkdir(parents=True)
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size_mb}m,mode=0700", "tmpfs", str(where)],
        capture_output=True,
        text=True,
    )
    if made.returncode != 0:
        why = f"cannot mount a tmpfs here ({made.stderr.strip()}): needs root"
        if os.environ.get("TEXGEN_REQUIRE_MOUNT"):
            pytest.fail(why)
        pytest.skip(why)
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def fill(ballast: Path, leave: int) -> None:
    """Grow ``ballast`` until ``leave`` bytes are free (0: until a write finds no room)."""
    fd = os.open(ballast, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        while (room := free_bytes(ballast.parent) - leave) > 0 or leave == 0:
            try:
                os.write(fd, b"\0" * max(4096, min(room, MB)))
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
                return
    finally:
        os.close(fd)


def png_bytes() -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def submit(c: httpx.Client, doc: dict[str, object]) -> str:
    r = c.post("/v1/jobs", json=doc)
    assert r.status_code == 202, r.text
    return str(r.json()["id"])


def served_whole(c: httpx.Client, disk: Path, job_id: str) -> int:
    """Every file of a succeeded job downloads with the sha256 its manifest recorded (a frame
    ``frame_0001.png`` is served as ``frames/1.png``); returns the bytes it stores."""
    (manifest,) = (disk / "results" / job_id).glob("*/manifest.json")
    files = json.loads(manifest.read_text())["files"]
    for name, entry in files.items():
        route = name
        if name.startswith("frame_"):
            stem, ext = name.removeprefix("frame_").split(".")
            route = f"frames/{int(stem)}.{ext}"
        r = c.get(f"/v1/jobs/{job_id}/{route}")
        assert r.status_code == 200, (name, r.text)
        assert hashlib.sha256(r.content).hexdigest() == entry["sha256"], name
    return sum(int(e["size"]) for e in files.values())


def test_disk_full_mid_job_then_507_then_back_by_itself(tmp_path: Path) -> None:
    with tiny_disk(tmp_path / "disk", DISK_MB) as disk:
        srv = Server(
            disk, workers=1, result_cache=0, max_attempts=1,
            disk_reserve_mb=RESERVE_MB, disk_min_free_mb=FLOOR_MB,
        )  # fmt: skip
        srv.log = tmp_path / "server.log"  # the log is not on the disk that fills
        srv.start()
        try:
            with srv.client() as c:
                _drill(c, disk)
        finally:
            srv.stop()
        db = sqlite3.connect(disk / "jobs.sqlite")
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        db.close()


def _drill(c: httpx.Client, disk: Path) -> None:
    assert (disk / RESERVE_NAME).stat().st_blocks * 512 >= RESERVE_MB * MB
    kept = wait_terminal(c, submit(c, scene()))
    assert kept["status"] == "succeeded"
    ballast = disk / "ballast"
    fill(ballast, leave=(FLOOR_MB + 1) * MB)  # room for the floor: the big job is taken
    big = wait_terminal(c, submit(c, big_scene()), timeout=120)
    assert big["status"] == "failed", big
    assert big["error"]["kind"] == "storage", big["error"]
    assert "the disk is full" in big["error"]["message"]
    assert c.get(f"/v1/jobs/{big['id']}/frames/0.png").status_code == 409
    assert not list((disk / "results").glob(f"{big['id']}/*/manifest.json"))

    fill(ballast, leave=0)  # full
    refused = [
        c.post("/v1/jobs", json=scene()),
        c.post("/v1/assets", content=png_bytes(), headers={"content-type": "image/png"}),
    ]
    for r in refused:
        assert r.status_code == 507, r.text
        assert r.headers["content-type"] == "application/problem+json"
        assert int(r.headers["retry-after"]) >= 1
        assert r.json()["type"].endswith("insufficient-storage")
    assert c.get(f"/v1/jobs/{kept['id']}").json()["status"] == "succeeded"
    served_whole(c, disk, kept["id"])
    assert c.delete(f"/v1/jobs/{big['id']}").status_code == 204  # committed on a full disk
    assert c.delete(f"/v1/jobs/{kept['id']}").status_code == 204
    assert c.get(f"/v1/jobs/{kept['id']}").status_code == 404

    ballast.unlink()  # the space is back: nothing to do but ask again
    again = wait_terminal(c, submit(c, scene()))
    assert again["status"] == "succeeded", again
    served_whole(c, disk, again["id"])
    r = c.post("/v1/assets", content=png_bytes(), headers={"content-type": "image/png"})
    assert r.status_code == 201, r.text
    assert (disk / RESERVE_NAME).stat().st_blocks * 512 >= RESERVE_MB * MB  # held again
