"""Uploaded assets: files named by the sha256 of their bytes, with a small JSON sidecar."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

from renderer.assets import AssetData
from schemas.jobs import Asset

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


class AssetStore:
    def __init__(self, root: Path) -> None:
        self.root = root
        root.mkdir(parents=True, exist_ok=True)

    def _path(self, asset_id: str) -> Path:
        return self.root / asset_id[:2] / asset_id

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
        path = self._path(asset_id)
        if path.exists():
            return self.info(asset_id) or asset, False
        path.parent.mkdir(parents=True, exist_ok=True)
        for target, payload in (
            (path.with_suffix(".json"), asset.model_dump_json().encode()),
            (path, data),
        ):
            fd, tmp = tempfile.mkstemp(dir=path.parent)
            with os.fdopen(fd, "wb") as f:
                f.write(payload)
            os.replace(tmp, target)
        return asset, True

    def info(self, asset_id: str) -> Asset | None:
        side = self._path(asset_id).with_suffix(".json")
        if len(asset_id) != 64 or not side.exists():
            return None
        return Asset.model_validate(json.loads(side.read_text()))

    def path(self, asset_id: str) -> Path | None:
        p = self._path(asset_id)
        return p if len(asset_id) == 64 and p.exists() else None

    def lookup(self, asset_id: str) -> AssetData:
        """The renderer's ``AssetLookup``: raises ``KeyError`` for an unknown id."""
        info, path = self.info(asset_id), self.path(asset_id)
        if info is None or path is None:
            raise KeyError(asset_id)
        return AssetData(path.read_bytes(), info.format)
