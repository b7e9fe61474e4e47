"""Uploaded assets: files named by the sha256 of their bytes, with a small JSON sidecar."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import IO

from renderer.assets import AssetData
from schemas.jobs import Asset
from service.files import location

MESH_MEDIA = {
    "obj": "model/obj",
    "glb": "model/gltf-binary",
    "gltf": "model/gltf+json",
    "ply": "application/octet-stream",
    "stl": "model/stl",
    "off": "application/octet-stream",
}

OTHER_MEDIA = "application/octet-stream"
IMAGE_MEDIA = ("image/png", "image/jpeg", "image/x-exr")
ASSET_MEDIA = tuple(dict.fromkeys([*IMAGE_MEDIA, *MESH_MEDIA.values(), OTHER_MEDIA]))


def sniff_image(data: bytes) -> str | None:
    """The media type of a PNG, JPEG or OpenEXR file, from its magic bytes."""
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "image/png"
    if data.startswith(b"\xff\xd8\xff"):
        return "image/jpeg"
    if data.startswith(b"\x76\x2f\x31\x01"):
        return "image/x-exr"
    return None


class AssetStore(location.Location):
    """Assets in a directory or a bucket (DESIGN §20): ``<id[:2]>/<id>`` holds the bytes and
    ``<id[:2]>/<id>.json`` the sidecar, written after the bytes — an asset exists once its
    sidecar does, so a half-written upload is never seen. Which tenant uploaded what is the
    job store's business (§18); bytes are stored once for everyone."""

    def _path(self, asset_id: str) -> str:
        return f"{self.root}/{asset_id[:2]}/{asset_id}"

    def put(self, data: bytes, *, media_type: str, fmt: str | None) -> tuple[Asset, bool]:
        """Store bytes (once); returns the asset and whether it is new."""
        asset_id = hashlib.sha256(data).hexdigest()
        asset = Asset(
            id=asset_id,
            size=len(data),
            media_type=media_type,
            format=fmt,
            kind="mesh" if fmt else "image" if media_type in IMAGE_MEDIA else "other",
        )
        if self.info(asset_id) is not None:  # the bytes are here; the answer is the caller's
            return asset, False
        path = self._path(asset_id)
        sidecar = asset.model_dump_json().encode()
        if self.local:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            for target, payload in ((path, data), (path + ".json", sidecar)):
                fd, tmp = tempfile.mkstemp(dir=Path(path).parent)
                with os.fdopen(fd, "wb") as f:
                    f.write(payload)
                os.replace(tmp, target)
        else:
            self.fs.pipe_file(path, data)
            self.fs.pipe_file(path + ".json", sidecar)  # last: the asset exists
        return asset, True

    def info(self, asset_id: str) -> Asset | None:
        if len(asset_id) != 64:
            return None
        try:
            side = self.fs.cat_file(self._path(asset_id) + ".json")
        except FileNotFoundError:
            return None
        return Asset.model_validate(json.loads(side))

    def local_path(self, asset_id: str) -> Path | None:
        """The bytes as a local file (a FileResponse), when the store is a directory."""
        if not self.local:
            return None
        p = Path(self._path(asset_id))
        return p if len(asset_id) == 64 and p.is_file() else None

    def open(self, asset_id: str) -> IO[bytes]:
        f: IO[bytes] = self.fs.open(self._path(asset_id), "rb")
        return f

    def remove(self, asset_id: str) -> None:
        """The bytes, once no tenant has them: the sidecar first (then it is no asset)."""
        for path in (self._path(asset_id) + ".json", self._path(asset_id)):
            try:
                self.fs.rm_file(path)
            except FileNotFoundError:
                pass

    def lookup(self, asset_id: str) -> AssetData:
        """The renderer's ``AssetLookup``: raises ``KeyError`` for an unknown id."""
        info = self.info(asset_id)
        if info is None:
            raise KeyError(asset_id)
        return AssetData(self.fs.cat_file(self._path(asset_id)), info.format)
