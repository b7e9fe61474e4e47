"""Where finished jobs' files live: a local directory (the embedded default, or a volume
shared by the API and every worker) or any fsspec URL (``s3://bucket/texgen``)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import IO, Any

import fsspec
from fsspec.implementations.local import LocalFileSystem


class ResultStore:
    def __init__(self, url: str | Path) -> None:
        self.url = str(url)
        fs, root = fsspec.core.url_to_fs(self.url)
        self.fs: Any = fs
        self.root = root.rstrip("/")
        self.local = isinstance(fs, LocalFileSystem)
        if self.local:
            Path(self.root).mkdir(parents=True, exist_ok=True)

    def _path(self, job_id: str, name: str | None = None) -> str:
        base = f"{self.root}/{job_id}"
        return f"{base}/{name}" if name else base

    def local_path(self, job_id: str, name: str) -> Path | None:
        """The file as a local path (for a FileResponse), when the store is local."""
        if not self.local:
            return None
        p = Path(self._path(job_id, name))
        return p if p.is_file() else None

    def exists(self, job_id: str, name: str) -> bool:
        return bool(self.fs.exists(self._path(job_id, name)))

    def open(self, job_id: str, name: str) -> IO[bytes]:
        f: IO[bytes] = self.fs.open(self._path(job_id, name), "rb")
        return f

    def publish(self, tmp: Path, job_id: str) -> None:
        """Move a finished attempt's directory into place. The files are a deterministic
        function of the scene (the report's timings aside), so when a duplicate run of the
        same job got there first, keeping either is right."""
        if self.local:
            final = Path(self._path(job_id))
            if final.exists():
                shutil.rmtree(tmp, ignore_errors=True)
                return
            try:
                os.replace(tmp, final)
            except OSError:  # another filesystem (a shared volume): copy, then rename there
                staging = final.with_name(f".{final.name}.{os.getpid()}")
                shutil.copytree(tmp, staging)
                try:
                    os.replace(staging, final)
                except OSError:
                    shutil.rmtree(staging, ignore_errors=True)  # a duplicate run won
                shutil.rmtree(tmp, ignore_errors=True)
            return
        self.fs.put(f"{tmp}/", self._path(job_id) + "/", recursive=True)
        shutil.rmtree(tmp, ignore_errors=True)

    def remove(self, job_id: str) -> None:
        if self.local:
            shutil.rmtree(self._path(job_id), ignore_errors=True)
        elif self.fs.exists(self._path(job_id)):
            self.fs.rm(self._path(job_id), recursive=True)
