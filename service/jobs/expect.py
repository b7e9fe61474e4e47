"""Render tests on the service (DESIGN §25): a job's ``expect`` checked at submit (its
references are the tenant's images of the frame's size), and the comparison a worker runs
after the render — or, for a cache hit, on the earlier job's files — writing
``diff_NNNN.png`` beside the frames and the ``comparison`` into the report."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from renderer.assets import AssetLookup
from schemas import Scene
from schemas.expect import Comparison, Expect, overall
from schemas.jobs import ProblemDetail
from service.core.errors import ProblemError
from service.files.assets import sniff_image

SUFFIX = {"image/png": "png", "image/x-exr": "exr"}


def diff_name(frame: int) -> str:
    return f"diff_{frame:04d}.png"


def _reference_problem(scene: Scene, data: bytes) -> str | None:
    """Why these bytes cannot be the reference of one of the scene's frames (None: they can)."""
    from renderer.compare import CompareError, image_size

    fmt = SUFFIX.get(sniff_image(data) or "")
    if fmt is None:
        return "a reference is a PNG or an OpenEXR image"
    if fmt not in scene.output.formats:
        return f"an {fmt} reference is compared with frame_NNNN.{fmt}: add {fmt!r} to formats"
    try:
        w, h = image_size(data, "." + fmt)
    except CompareError as exc:
        return str(exc)
    want = (scene.output.width, scene.output.height)
    if (w, h) != want:
        return f"the reference is {w}×{h}, the frames {want[0]}×{want[1]}"
    return None


def check_references(
    scene: Scene, owned: Any, lookup: AssetLookup, *, prefix: str = "", where: str = ""
) -> None:
    """Each reference is an asset the tenant uploaded (``owned(id)``; else answered as no
    asset, DESIGN §18), a PNG or EXR the scene writes, of the frames' size: else a 422 at
    ``/expect/references/<frame>/asset``."""
    if scene.expect is None:
        return
    problems = []
    for key, ref in sorted(scene.expect.references.items(), key=lambda kv: int(kv[0])):
        ptr = f"{prefix}/expect/references/{key}/asset"
        if not owned(ref.asset):
            why: str | None = f"no asset {ref.asset}: upload it to /v1/assets first"
        else:
            why = _reference_problem(scene, lookup(ref.asset).data)
        if why is not None:
            problems.append(ProblemDetail(pointer=ptr, message=where + why))
    if problems:
        raise ProblemError(422, "the scene's expect names unusable references", errors=problems)


def compare_outputs(scene: Scene, out_dir: Path, lookup: AssetLookup) -> dict[str, Any]:
    """Compare the frames in ``out_dir`` with ``scene.expect``'s references, write each
    ``diff_NNNN.png`` there; the comparison as the report stores it (``diff``: the file)."""
    from renderer.compare import compare_frame, read_pair, write_diff

    expect: Expect = scene.expect  # type: ignore[assignment]
    frames = []
    for k in expect.frames():
        ref = expect.references[str(k)]
        data = lookup(ref.asset).data
        fmt = SUFFIX.get(sniff_image(data) or "", "png")
        new, old = read_pair(out_dir / f"frame_{k:04d}.{fmt}", data, "." + fmt)
        result = compare_frame(
            k,
            new,
            old,
            expect,
            reference=ref.asset,
            hdr=fmt == "exr",
            background=scene.output.background,
        )
        write_diff(out_dir / diff_name(k), result.diff)
        frames.append(result.comparison.model_copy(update={"diff": diff_name(k)}))
    return Comparison(
        verdict=overall([f.verdict for f in frames]),
        metric=expect.metric,
        region=expect.region,
        fail=expect.fail_at(),
        fail_percent=None if expect.metric == "psnr" else expect.fail_share() * 100,
        warn=expect.warn_at(),
        warn_percent=None if expect.metric == "psnr" else expect.warn_share() * 100,
        frames=frames,
    ).model_dump(mode="json")
