"""The anisotropy bound (DESIGN §22): on a software rasteriser, whose anisotropic filter scans
the whole footprint (renderer/anisotropy.py), a sampler filters at anisotropy 1 unless
``quality.software_anisotropy`` is ``driver``; elsewhere it gets what is asked. The time
itself is a row of bench/render.py."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from renderer.anisotropy import anisotropy, software
from renderer.gl.context import get_context
from tests.helpers import gl_frame

LLVMPIPE = "llvmpipe (LLVM 15.0.6, 256 bits)"
GPU = "NVIDIA H100 80GB HBM3/PCIe/SSE2"


@pytest.mark.parametrize("asked", [1, 2, 4, 16])
def test_a_software_rasteriser_filters_isotropically(asked: int) -> None:
    assert anisotropy(asked, LLVMPIPE, 16.0, "isotropic") == 1.0
    assert anisotropy(asked, "softpipe", 16.0, "isotropic") == 1.0
    assert anisotropy(asked, LLVMPIPE, 16.0, "driver") == float(asked)
    assert anisotropy(asked, GPU, 16.0, "isotropic") == float(asked)
    assert anisotropy(asked, GPU, 8.0, "isotropic") == float(min(asked, 8))
    assert not software(GPU)


def scene(**quality: Any) -> dict[str, Any]:
    """A plane seen at a slant with a minified, rotated checker (linear: no mip chain) —
    where llvmpipe's anisotropic filter gives other pixels, in milliseconds at this size."""
    return {
        "mesh": {"builtin": "plane", "subdivisions": 2},
        "model": {"rotate_deg": [-60, 0, 0]},
        "textures": {"c": {"builtin": "checker", "size": 64}},
        "layers": [
            {
                "effect": "matrix",
                "texture": "c",
                "filter": "linear",
                "anisotropy": 4,
                "rotate_deg": 30,
                "scale": [3, 3],
            },
        ],
        "output": {"width": 24, "height": 24},
        "quality": {"msaa": 0, **quality},
    }


@pytest.mark.gl
def test_the_cap_is_there_on_this_gl() -> None:
    one = gl_frame({**scene(anisotropy=1)})
    capped = gl_frame(scene())
    if not software(str(get_context().info["GL_RENDERER"])):
        pytest.skip("a GPU keeps the anisotropy asked for")
    assert np.array_equal(capped, one)  # the frame at anisotropy 1, exactly
    driver = gl_frame(scene(software_anisotropy="driver"))
    assert not np.array_equal(driver, one)  # the knob reaches the driver's filter
