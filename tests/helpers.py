"""Helpers for render tests: run a scene in-process and get its GL job."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from renderer.gl.context import get_context
from renderer.gl.draw import JobGL
from renderer.gl.programs import program_cache
from renderer.inputs import load_inputs
from schemas import Scene, parse_scene


@contextmanager
def gl_job(doc: dict[str, Any]) -> Iterator[tuple[JobGL, Any, Scene]]:
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    ctx = get_context()
    programs = program_cache(ctx)
    job = JobGL.for_scene(ctx, programs, scene, inputs.env)
    try:
        yield job, inputs, scene
    finally:
        job.release()
        assert ctx.error == "GL_NO_ERROR"


def gl_frame(doc: dict[str, Any], t: float = 0.0) -> Any:
    """One frame of a scene, linear RGBA float32, top row first."""
    with gl_job(doc) as (job, _, _):
        job.draw(t)
        job.finish()
        return job.read().copy()
