"""Where finished jobs' files live (DESIGN §20): a local directory or a bucket (``s3://…``),
the one class that knows their paths.

Publishing is atomic: an attempt uploads its files under a prefix of its own,
``<job>/<attempt>/``, and writes ``manifest.json`` (each file's sha256 and size) there last —
the object-store analogue of write-to-temp-then-rename. The job becomes ``succeeded`` only
after that, recording the attempt and the manifest in its report, and downloads read only what
the manifest lists, from that prefix. A prefix without a manifest is a dead attempt (its worker
died mid-upload, or the store went away): nothing reads it, and ``clean`` removes it once it
is older than any attempt can run. A job answered from the cache shares its source's prefix;
``remove`` takes a job's whole directory when the last job that refers to it goes (§11).

Results of jobs published before attempts had prefixes (files directly in ``<job>/``) are
read the same way with the attempt ``""``."""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import time
from pathlib import Path
from typing import IO, Any

from service.files import location

MANIFEST = "manifest.json"
SWEEPS = "sweeps"  # the sweep records' folder (job ids are 16 characters: no job has this name)


def manifest_of(directory: Path) -> dict[str, dict[str, Any]]:
    """Each file's sha256 (hex) and size: the downloads' ETags and lengths."""
    out: dict[str, dict[str, Any]] = {}
    for path in sorted(directory.iterdir()):
        if path.is_file():
            h = hashlib.sha256()
            with path.open("rb") as f:
                while block := f.read(1 << 20):
                    h.update(block)
            out[path.name] = {"sha256": h.hexdigest(), "size": path.stat().st_size}
    return out


class ResultStore(location.Location):
    def _path(self, files: str, attempt: str = "", name: str | None = None) -> str:
        base = f"{self.root}/{files}/{attempt}" if attempt else f"{self.root}/{files}"
        return f"{base}/{name}" if name else base

    def local_path(self, files: str, attempt: str, name: str) -> Path | None:
        """The file as a local path (for a FileResponse), when the store is local."""
        if not self.local:
            return None
        p = Path(self._path(files, attempt, name))
        return p if p.is_file() else None

    def exists(self, files: str, attempt: str, name: str) -> bool:
        return bool(self.fs.exists(self._path(files, attempt, name)))

    def open(self, files: str, attempt: str, name: str) -> IO[bytes]:
        f: IO[bytes] = self.fs.open(self._path(files, attempt, name), "rb")
        return f

    def presigned(self, files: str, attempt: str, name: str, expires_s: int) -> str | None:
        """A URL that serves the file for ``expires_s`` seconds without credentials (a bucket
        only; None for a directory)."""
        if not hasattr(self.fs, "url"):  # a directory, or a store that cannot presign
            return None
        url: str = self.fs.url(self._path(files, attempt, name), expires=expires_s)
        return url

    def publish(self, tmp: Path, job_id: str) -> tuple[str, dict[str, dict[str, Any]]]:
        """Upload a finished attempt's directory under a prefix of its own, then its
        manifest; returns (the attempt, the manifest). ``tmp`` is gone after. A failure of the
        store raises (the attempt is retried): what was uploaded has no manifest, so it is
        never read, and ``clean`` removes it."""
        manifest = manifest_of(tmp)
        attempt = f"{int(time.time())}-{secrets.token_hex(4)}"
        final = self._path(job_id, attempt)
        body = json.dumps({"attempt": attempt, "files": manifest}, sort_keys=True).encode()
        if self.local:
            Path(final).parent.mkdir(parents=True, exist_ok=True)
            try:
                os.replace(tmp, final)
            except OSError:  # another filesystem (a shared volume): copy, then rename there
                staging = f"{final}.part"
                shutil.copytree(tmp, staging)
                os.replace(staging, final)
                shutil.rmtree(tmp, ignore_errors=True)
            part = Path(final) / f".{MANIFEST}.part"
            part.write_bytes(body)
            os.replace(part, Path(final) / MANIFEST)
            return attempt, manifest
        try:
            for name in manifest:
                self.fs.put_file(str(tmp / name), f"{final}/{name}")
            self.fs.pipe_file(f"{final}/{MANIFEST}", body)  # last: the attempt is visible
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return attempt, manifest

    def manifest(self, files: str, attempt: str) -> dict[str, Any] | None:
        """The manifest an attempt published, or None (a dead or unknown attempt)."""
        try:
            text = self.fs.cat_file(self._path(files, attempt, MANIFEST))
        except FileNotFoundError:
            return None
        data: dict[str, Any] = json.loads(text)
        return data

    def remove(self, files: str) -> None:
        """A job's directory, every attempt in it."""
        if self.local:
            shutil.rmtree(self._path(files), ignore_errors=True)
        elif self.fs.exists(self._path(files)):
            self.fs.rm(self._path(files), recursive=True)

    def clean(self, older_than_s: float, now: float | None = None) -> list[str]:
        """Remove the attempts that never wrote a manifest and whose newest file is older
        than ``older_than_s`` (no attempt runs that long); returns their prefixes.

        One flat listing of the prefix (``find``: S3's ListObjectsV2 pages of 1,000 keys),
        grouped by job and attempt — not a listing per job and per attempt, which cost a
        request each (``bench/cleaner.py``: 8 ms a job on S3, every interval)."""
        now = time.time() if now is None else now
        try:
            found = self.fs.find(self.root, withdirs=False, detail=True)
        except FileNotFoundError:
            return []
        attempts: dict[str, list[dict[str, Any]]] = {}
        base = self.root.rstrip("/") + "/"
        for path, info in found.items():
            parts = str(path).removeprefix(base).split("/")
            # job/attempt/name…; a file of the old layout (job/name) and sweeps are not attempts
            if len(parts) < 3 or parts[0] == SWEEPS:
                continue
            attempts.setdefault(f"{base}{parts[0]}/{parts[1]}", []).append(info)
        gone = []
        for prefix, files in sorted(attempts.items()):
            if any(str(f["name"]).rstrip("/").endswith(f"/{MANIFEST}") for f in files):
                continue
            newest = max((_mtime(f) for f in files), default=0.0)
            if now - newest > older_than_s:
                self.fs.rm(prefix, recursive=True)
                gone.append(prefix)
        return gone


def _mtime(entry: dict[str, Any]) -> float:
    """An entry's modification time as a POSIX timestamp (a directory: mtime; S3:
    LastModified; fsspec's memory store: created)."""
    value = entry.get("mtime", entry.get("LastModified", entry.get("created")))
    if value is None:
        return 0.0
    if hasattr(value, "timestamp"):
        return float(value.timestamp())
    return float(value)
