"""A valid scene fits the GL (DESIGN §28): the workers' GL limits in ``/readyz``, as their GL
reports them; a scene whose draw target the GL cannot make is a 422 at submit, naming the
knob; and the rules of ``service.jobs.fit`` agree with llvmpipe itself."""

from __future__ import annotations

from typing import Any

import pytest

from schemas import parse_scene
from service.jobs import fit
from tests.api.server import Server

pytestmark = pytest.mark.gl


def doc(side: int, ss: int, msaa: int, height: int | None = None) -> dict[str, Any]:
    return {
        "mesh": {"builtin": "cube"},
        "textures": {"grid": {"builtin": "uv-grid", "size": 32}},
        "layers": [{"effect": "matrix", "texture": "grid"}],
        "frames": {"times": [0.0]},
        "quality": {"supersample": ss, "msaa": msaa},
        "output": {"width": side, "height": height or side, "formats": ["png"]},
    }


CASES = [  # (width, height, supersample, msaa) by llvmpipe's 2 GiB attachment
    (4096, 4096, 2, 4),  # 4 GiB: the scene that failed after 11.8 GB
    (4096, 2048, 2, 4),  # 8192 × 4096 × 4 samples: 2 GiB exactly, made
    (4096, 2049, 2, 4),  # one row more (padded to 64): refused
    (4096, 4096, 2, 0),  # 1 GiB
    (4096, 4096, 1, 2),  # 2 samples are 4: 1 GiB
    (2896, 2896, 2, 2),  # 5792² × 4: made, refused by the rule (it pads both sides)
]


def test_readyz_publishes_the_workers_gl_limits(server: Server) -> None:
    from renderer.gl.context import get_context

    info = get_context().info  # the same GL as the workers' (llvmpipe here and in CI)
    with server.client() as c:
        ready = c.get("/readyz").json()
    gl = ready["gl_limits"]
    assert gl["source"] == "workers"
    assert gl["max_texture_size"] == info["GL_MAX_TEXTURE_SIZE"]
    assert gl["max_renderbuffer_size"] == info["GL_MAX_RENDERBUFFER_SIZE"]
    assert gl["max_samples"] == info["GL_MAX_SAMPLES"]
    assert gl["max_attachment_mb"] == 2048 and gl["memory_budget_mb"] == 8192
    assert all(w["gl_limits"]["max_samples"] == gl["max_samples"] for w in ready["workers"])


def test_the_attachment_rule_never_passes_what_the_gl_refuses() -> None:
    """Every draw target the rule lets through, llvmpipe makes (the rule may refuse a little
    more: it pads both sides); the scene that failed after 11.8 GB is refused by both."""
    import moderngl

    from renderer.gl.context import get_context, idle_framebuffer

    ctx = get_context()
    gl_samples = int(ctx.info["GL_MAX_SAMPLES"])

    def gl_makes(w: int, h: int, samples: int) -> bool:
        made: list[Any] = []
        try:
            made.append(ctx.renderbuffer((w, h), 4, samples=samples, dtype="f4"))
            made.append(ctx.framebuffer([made[0]]))
            made[1].use()
            return True
        except moderngl.Error:
            return False
        finally:  # nothing left behind in the process's one context
            for obj in reversed(made):
                obj.release()
            idle_framebuffer(ctx).use()
            _ = ctx.error

    refused = 0
    for w, h, ss, msaa in CASES:
        scene = parse_scene(doc(w, ss, msaa, h))
        fits = fit.attachment_bytes(scene, gl_samples) <= 2048 * fit.MB
        makes = gl_makes(w * ss, h * ss, min(msaa, gl_samples))
        assert makes or not fits, (w, h, ss, msaa)
        refused += not fits
    assert refused == 3
    assert not gl_makes(8192, 8192, 4)
    assert fit.attachment_bytes(parse_scene(doc(4096, 2, 4)), gl_samples) > 2048 * fit.MB


def test_a_scene_the_gl_cannot_make_is_a_422_at_its_knob(server: Server) -> None:
    with server.client() as c:
        for body, pointer in [
            (doc(4096, 2, 4), "/quality/supersample"),  # 4 GiB of colour: after 11.8 GB, once
            (doc(4096, 2, 2), "/quality/supersample"),  # llvmpipe gives 4 samples for 2
            ({**doc(4096, 1, 4), "quality": "exact"}, "/quality"),  # a preset: ss 2, msaa 8
        ]:
            r = c.post("/v1/jobs", json=body)
            assert r.status_code == 422, r.text
            errors = r.json()["errors"]
            assert {e["pointer"] for e in errors} == {pointer}, errors
            assert any("2048 MB at most" in e["message"] for e in errors)
            assert c.post("/v1/render", json=body).status_code == 422
