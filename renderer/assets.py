"""Inputs stored outside the scene: uploaded assets, looked up by content hash.

The renderer does not know where assets live; whoever runs it (the service's worker, a test)
passes an ``AssetLookup``. A lookup of an unknown id raises ``KeyError``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class AssetData:
    """An asset's bytes and the mesh format it was uploaded with (``None`` for images, whose
    format OIIO reads from the bytes)."""

    data: bytes
    format: str | None = None


AssetLookup = Callable[[str], AssetData]


def no_assets(asset_id: str) -> AssetData:
    raise KeyError(asset_id)
