"""Encoder threads beside the GL: llvmpipe's threads are counted out, at least one is left."""

from __future__ import annotations

import pytest

from renderer.gl.context import encoder_threads, get_context

pytestmark = pytest.mark.gl


def test_encoders_get_the_cores_llvmpipe_leaves(monkeypatch: pytest.MonkeyPatch) -> None:
    ctx = get_context()
    if "llvmpipe" not in ctx.info["GL_RENDERER"]:
        pytest.skip("a GPU: every core is the encoders'")
    monkeypatch.setattr("os.cpu_count", lambda: 8)
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    assert encoder_threads(ctx) == 1  # llvmpipe on every core: one encoder beside it
    monkeypatch.setenv("LP_NUM_THREADS", "6")
    assert encoder_threads(ctx) == 2
    monkeypatch.setenv("LP_NUM_THREADS", "12")
    assert encoder_threads(ctx) == 1
