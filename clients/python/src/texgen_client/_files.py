"""Where a job's outputs go on disk, and their sha256 (what the service sends as ETag)."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

FRAME = re.compile(r"/frames/(\d+)\.(\w+)$")
BLOCK = 1 << 20


def local_name(url: str) -> str:
    """The file name a result gets locally: frames as ``texgen render`` names them
    (``frame_0000.png``), everything else by the last part of its path."""
    found = FRAME.search(url.split("?", 1)[0])
    if found:
        return f"frame_{int(found.group(1)):04d}.{found.group(2)}"
    return url.split("?", 1)[0].rstrip("/").rsplit("/", 1)[-1]


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        while block := f.read(BLOCK):
            digest.update(block)
    return digest.hexdigest()


def etag_digest(etag: str | None) -> str | None:
    """The sha256 an ETag names (``"…"`` or ``W/"…"``), or None."""
    if not etag:
        return None
    value = etag.strip().removeprefix("W/").strip('"')
    return value if re.fullmatch(r"[0-9a-f]{64}", value) else None
