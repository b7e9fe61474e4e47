"""Room on the disk (DESIGN §28, disk full): how much is free where the service writes, what a
write that found none looks like, and the reserve that keeps the job store writable.

The job store (SQLite, under the data directory) shares its file system with the scratch
space and, by default, the results and assets. When that file system fills, a client frees
space by deleting jobs and assets — and a delete is a write: SQLite needs pages of its WAL to
commit it, and a transaction that meets ``SQLITE_FULL`` is rolled back whole. So the store
holds a **reserve**: a file of ``disk_reserve_mb`` allocated on the data directory's file
system (``posix_fallocate``: real blocks, on tmpfs too). Before each write transaction, when
less than the reserve is free, the store releases it; it is made again once
``disk_min_free_mb`` more than it is free. Below ``disk_min_free_mb`` free, submits and uploads
answer ``507`` with ``Retry-After`` (no new work is taken on), the pool starts no job, GET and
DELETE go on — so the reserve is spent only on the store's own commits.

A free-space check before every write alone would not do: a running render writes past any
threshold. A reserve inside SQLite (free pages) would not either: in WAL mode every commit
appends to the WAL file first."""

from __future__ import annotations

import errno
import os
import sqlite3
import threading
from pathlib import Path

RESERVE_NAME = ".texgen-reserve"
NEARLY_NONE = 1 << 20
"""Free bytes under which a failed write is taken for a full disk (a write that failed for
want of space leaves the file system all but exhausted)."""
FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)


def free_bytes(path: str | os.PathLike[str]) -> int:
    """Bytes an unprivileged writer may still use on ``path``'s file system (its nearest
    existing parent's, for a path not made yet)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    st = os.statvfs(p)
    return st.f_bavail * st.f_frsize


def out_of_space(
    exc: BaseException, where: str | os.PathLike[str] | None = None, slack: int = 0
) -> bool:
    """Whether ``exc`` (or one it was raised from) is a write that found the disk full:
    ``ENOSPC`` / ``EDQUOT``, SQLite's ``SQLITE_FULL``, or a writer that says only that it
    failed (OpenImageIO: "Failed OpenEXR write") on a file system ``where`` that is full —
    within ``slack`` (the job store's reserve, which it may have released since)."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, OSError) and seen.errno in FULL_ERRNOS:
            return True
        if isinstance(seen, sqlite3.OperationalError) and _sqlite_full(seen):
            return True
        seen = seen.__cause__ or seen.__context__
    if where is None:
        return False
    try:
        return free_bytes(where) < NEARLY_NONE + slack
    except OSError:
        return False


def _sqlite_full(exc: sqlite3.OperationalError) -> bool:
    return getattr(exc, "sqlite_errorcode", None) == sqlite3.SQLITE_FULL or "disk is full" in str(
        exc
    )


def full_message(where: str | os.PathLike[str], exc: BaseException | None = None) -> str:
    """What a job's error or a 507 says."""
    text = f"the disk is full: no space left on {where}"
    return f"{text} ({type(exc).__name__}: {exc})" if exc is not None else text


class DiskRoom:
    """The data directory's room: the reserve and the free-space floor (see the module)."""

    def __init__(
        self, data_dir: Path, *, reserve_bytes: int, min_free_bytes: int, also: list[Path]
    ) -> None:
        self.data_dir = data_dir
        self.paths = list(dict.fromkeys([data_dir, *also]))
        self.reserve = data_dir / RESERVE_NAME
        self.reserve_bytes, self.min_free_bytes = reserve_bytes, min_free_bytes
        self.lock = threading.Lock()
        self.released = False
        self.hold()

    def hold(self) -> bool:
        """Make the reserve (when there is room for it and the floor); True when it is held."""
        with self.lock:
            if self.reserve_bytes <= 0:
                return False
            if self.reserve.exists() and self.reserve.stat().st_blocks * 512 >= self.reserve_bytes:
                self.released = False
                return True
            if free_bytes(self.data_dir) < self.reserve_bytes + self.min_free_bytes:
                self.released = True
                return False
            self.data_dir.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.reserve, os.O_CREAT | os.O_WRONLY, 0o600)
            try:
                os.posix_fallocate(fd, 0, self.reserve_bytes)
            except OSError:
                os.close(fd)
                self.reserve.unlink(missing_ok=True)
                self.released = True
                return False
            os.close(fd)
            self.released = False
            return True

    def release(self) -> None:
        with self.lock:
            self.reserve.unlink(missing_ok=True)
            self.released = self.reserve_bytes > 0

    def before_write(self) -> None:
        """The job store is about to write: spend the reserve when it may be needed, make it
        again when the room is back."""
        free = free_bytes(self.data_dir)
        if not self.released and free < self.reserve_bytes:
            self.release()
        elif self.released and free >= self.reserve_bytes + self.min_free_bytes:
            self.hold()

    def short(self) -> str | None:
        """Where less than the floor is free (None: room everywhere)."""
        if self.released and free_bytes(self.data_dir) >= self.reserve_bytes + self.min_free_bytes:
            self.hold()
        for path in self.paths:
            if free_bytes(path) < self.min_free_bytes:
                return str(path)
        return None
