"""A case rendered in this process (``texgen test`` without ``--service``): the renderer
and the comparison the service's workers run (``renderer.compare``)."""

from __future__ import annotations

from pathlib import Path

from service.rendertests.suite import Case, Outcome, compare_case, failed_to_render, inline_files


def renderer_key_here() -> str | None:
    """This process's GL renderer key (its context made once)."""
    from renderer.gl.context import get_context, renderer_string
    from schemas.expect import renderer_key

    return renderer_key(renderer_string(get_context()))


def frame_count(doc: dict[str, object]) -> int:
    from schemas import parse_scene

    return len(parse_scene(doc).times())


def run_case(case: Case, work: Path) -> list[Outcome]:
    """Render the case into ``work/<case>/`` and compare its frames with the references."""
    from renderer.render import render_scene
    from schemas import parse_scene

    scene = parse_scene(inline_files(case.scene, case.path.parent))
    out = work / case.name
    try:
        render_scene(scene, out)
    except Exception as exc:  # reported as the case's failure, the suite goes on
        return failed_to_render(case, f"the render failed: {type(exc).__name__}: {exc}")
    return compare_case(case, out, scene.output.background)
