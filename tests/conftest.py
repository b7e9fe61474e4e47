"""Shared fixtures: numpy raises on silent NaN/overflow, assets, GL. (The golden images are a
``texgen test`` suite, tests/render/golden: ``--update`` refreshes them.)"""

from __future__ import annotations

import base64
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
ASSETS = ROOT.parent / "shared" / "assets"


@pytest.fixture(autouse=True)
def _numpy_strict() -> Iterator[None]:
    np.random.seed(1234)
    old = np.seterr(divide="raise", over="raise", invalid="raise")
    yield
    np.seterr(**old)


@pytest.fixture(scope="session")
def assets() -> Path:
    if not ASSETS.is_dir():
        message = f"../shared/assets not found at {ASSETS}"
        if os.environ.get("TEXGEN_REQUIRE_ASSETS"):  # set by .ci/run: CI always has them
            pytest.fail(message)
        pytest.skip(message)
    return ASSETS


def b64(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode()


def asset_mesh(assets: Path, name: str) -> dict[str, Any]:
    return {"data": b64(assets / "meshes" / f"{name}.obj"), "format": "obj"}


def asset_texture(assets: Path, name: str) -> dict[str, Any]:
    return {"data": b64(assets / "textures" / name)}


@pytest.fixture(scope="session")
def gl() -> Any:
    from renderer.gl.context import get_context

    return get_context()
