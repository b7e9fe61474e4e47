from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.api.server import Server


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The contract tests' server: 2 workers, fault injection on, small limits."""
    srv = Server(
        tmp_path_factory.mktemp("serve"),
        workers=2,
        fault_injection=1,
        result_cache=0,  # these tests submit the same scene again and expect a render
        limit_body_bytes=2 * 1024 * 1024,
        queue_capacity=64,
    ).start()
    yield srv
    srv.stop()


TIGHT: dict[str, Any] = {
    # a server whose limits keep every schema-valid scene cheap to render (256² output,
    # 8 frames, small meshes and textures): what the schemathesis runs talk to
    "workers": 2,
    "queue_capacity": 16,
    "render_wait_s": 10,
    "time_limit_s": 30,
    "limit_output_side": 256,
    "limit_frames": 8,
    "limit_vertices": 20000,
    "limit_triangles": 40000,
    "limit_builtin_subdivisions": 16,
    "limit_texture_side": 256,
    "limit_texture_pixels": 4 * 256 * 256,
    "limit_body_bytes": 1024 * 1024,
}


def scene(**over: object) -> dict[str, object]:
    """A tiny scene: a textured cube, matrix layer, 32², two frames."""
    doc: dict[str, object] = {
        "mesh": {"builtin": "cube"},
        "textures": {"grid": {"builtin": "uv-grid", "size": 32}},
        "layers": [{"effect": "matrix", "texture": "grid", "scroll_per_s": [0.25, 0]}],
        "frames": {"times": [0.0, 0.5]},
        "output": {"width": 32, "height": 32, "formats": ["png", "exr"], "texcoords": "npz"},
    }
    doc.update(over)
    return doc


def static_scene(**over: object) -> dict[str, object]:
    """A multi-layer static view (DESIGN §24): an animated matrix layer under a sphere map,
    the pair that once failed on the default path; the camera holds, so the service's
    default ``frame_coherence: auto`` re-shades every frame."""
    layers = [
        {"effect": "matrix", "texture": "grid", "scroll_per_s": [0.25, 0]},
        {"effect": "sphere_map", "texture": "grid", "mode": "normal", "combine": "add",
         "strength": 0.5},
    ]  # fmt: skip
    return scene(**{"mesh": {"builtin": "sphere", "subdivisions": 3}, "layers": layers, **over})


def png_bytes() -> bytes:
    """A small PNG (8×8, one colour): an image asset to upload."""
    from PIL import Image

    out = io.BytesIO()
    Image.new("RGB", (8, 8), (200, 40, 40)).save(out, format="PNG")
    return out.getvalue()


def data_dir_of(srv: Server) -> Path:
    return srv.data_dir
