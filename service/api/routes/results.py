"""/v1/jobs/{id}/…: a succeeded job's files — frames, animations, texture coordinates, the
mask, the glTF scene, the bakes and the report — each with its sha256 as ETag."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Request, Response
from fastapi import Path as PathParam
from fastapi.responses import FileResponse

from renderer.export import GLB_FILE, USDZ_FILE
from renderer.pipeline import MASK, animation_name, frame_name
from schemas.jobs import JobStatus
from schemas.output import GLB, USDZ, bake_name
from service.api.auth import Principal, Reader
from service.api.deps import Svc
from service.api.http import JobId, file_response
from service.api.openapi import binary, downloaded
from service.backend.rows import JobRow
from service.core.errors import ProblemError
from service.jobs import lookup
from service.jobs.context import Services
from service.jobs.expect import diff_name
from service.jobs.presenters import has_mask

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])


GLB_MEDIA = "model/gltf-binary"
USDZ_MEDIA = "model/vnd.usdz+zip"  # IANA's registration for USDZ


def succeeded_row(services: Services, who: Principal, job_id: str) -> JobRow:
    """The caller's job, if it has succeeded: 404 if there is none, 409 before it has
    succeeded."""
    row = lookup.get(services, who.tenant, job_id)
    if row.status != JobStatus.succeeded:
        raise ProblemError(
            409, f"job {job_id} is {row.status.value}: results exist once it has succeeded"
        )
    return row


def result_file(
    request: Request,
    services: Services,
    who: Principal,
    job_id: str,
    name: str,
    media: str,
    filename: str | None = None,
) -> Response:
    """A succeeded job's file: 409 before it has succeeded, 404 if it has no such file."""
    row = succeeded_row(services, who, job_id)
    return file_response(request, services, row, name, media, filename)


def _frame(
    request: Request, services: Services, who: Principal, job_id: str, n: int, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    if fmt not in row.formats:
        # the job exists and has succeeded; what it was asked to make conflicts: 409
        raise ProblemError(409, f"job {job_id} was not asked for {fmt} frames")
    if n >= row.frames_total:
        raise ProblemError(
            404, f"job {job_id} has {row.frames_total} frames (0 to {row.frames_total - 1})"
        )
    media = "image/png" if fmt == "png" else "image/x-exr"
    return file_response(request, services, row, frame_name(n, fmt), media)


FrameNo = Annotated[int, PathParam(ge=0, le=1_000_000, description="frame index, from 0")]


@router.get(
    "/{job_id}/frames/{n}.png",
    response_class=FileResponse,
    operation_id="frame_png",
    responses=downloaded(binary("image/png")),
)
def frame_png(job_id: JobId, n: FrameNo, services: Svc, who: Reader, request: Request) -> Response:
    return _frame(request, services, who, job_id, n, "png")


@router.get(
    "/{job_id}/frames/{n}.exr",
    response_class=FileResponse,
    operation_id="frame_exr",
    responses=downloaded(binary("image/x-exr")),
)
def frame_exr(job_id: JobId, n: FrameNo, services: Svc, who: Reader, request: Request) -> Response:
    return _frame(request, services, who, job_id, n, "exr")


def _animation(
    request: Request, services: Services, who: Principal, job_id: str, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    if fmt not in row.formats:
        raise ProblemError(409, f"job {job_id} was not asked for {fmt} (output.formats)")
    return file_response(request, services, row, animation_name(fmt), f"image/{fmt}")


@router.get(
    "/{job_id}/frames.webp",
    response_class=FileResponse,
    operation_id="animation_webp",
    summary="Every frame in one animated WebP (lossless), when output.formats asks for webp",
    responses=downloaded(binary("image/webp")),
)
def animation_webp(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _animation(request, services, who, job_id, "webp")


@router.get(
    "/{job_id}/frames.gif",
    response_class=FileResponse,
    operation_id="animation_gif",
    summary="Every frame in one animated GIF, when output.formats asks for gif",
    responses=downloaded(binary("image/gif")),
)
def animation_gif(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _animation(request, services, who, job_id, "gif")


@router.get(
    "/{job_id}/texcoords.npz",
    response_class=FileResponse,
    operation_id="texcoords_npz",
    responses=downloaded(binary("application/x-npz")),
)
def texcoords_npz(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _texcoords(request, services, who, job_id, "npz")


@router.get(
    "/{job_id}/texcoords.json",
    response_class=FileResponse,
    operation_id="texcoords_json",
    responses=downloaded({"application/json": {"schema": {"type": "object"}}}),
)
def texcoords_json(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return _texcoords(request, services, who, job_id, "json")


def _texcoords(
    request: Request, services: Services, who: Principal, job_id: str, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    if row.texcoords != fmt:
        asked = "no coordinates" if row.texcoords == "none" else f"{row.texcoords} coordinates"
        raise ProblemError(409, f"job {job_id} was asked for {asked} (output.texcoords)")
    if fmt == "npz":
        name, media = "texcoords.npz", "application/x-npz"
        return file_response(request, services, row, name, media, name)
    return file_response(request, services, row, "texcoords.json", "application/json")


@router.get(
    "/{job_id}/mask.png",
    response_class=FileResponse,
    summary="Each layer's validity at each pixel of frame 0, when the scene asked for it"
    " (report.mask): bit i of red, green, blue = layer i valid; alpha = covered",
    operation_id="mask_png",
    responses=downloaded(binary("image/png")),
)
def mask_png(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    row = succeeded_row(services, who, job_id)
    if not has_mask(row):
        raise ProblemError(409, f"job {job_id} was not asked for a mask (report.mask)")
    return file_response(request, services, row, MASK, "image/png")


@router.get(
    "/{job_id}/scene.glb",
    response_class=FileResponse,
    summary="The scene as glTF (binary), when output.formats asks for glb: the mesh in the"
    " export's vertex order, each layer as glTF carries it (KHR_texture_transform,"
    " KHR_animation_pointer, baked uv sets, _TEXGEN_* attributes), the camera, the projectors",
    operation_id="scene_glb",
    responses=downloaded(binary(GLB_MEDIA)),
)
def scene_glb(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    row = succeeded_row(services, who, job_id)
    if GLB not in row.formats:
        raise ProblemError(409, f"job {job_id} was not asked for glb (output.formats)")
    return file_response(request, services, row, GLB_FILE, GLB_MEDIA, GLB_FILE)


@router.get(
    "/{job_id}/scene.usdz",
    response_class=FileResponse,
    summary="The scene as USD (a usdz package), when output.formats asks for usdz: the mesh in"
    " the export's vertex order with primvars:st, each layer as USD carries it"
    " (UsdTransform2d with time samples, baked st_i, texgen_strq_i, texgen_dir_i), the camera,"
    " the projectors, an equirect environment as a DomeLight (DESIGN §26)",
    operation_id="scene_usdz",
    responses=downloaded(binary(USDZ_MEDIA)),
)
def scene_usdz(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    row = succeeded_row(services, who, job_id)
    if USDZ not in row.formats:
        raise ProblemError(409, f"job {job_id} was not asked for usdz (output.formats)")
    return file_response(request, services, row, USDZ_FILE, USDZ_MEDIA, USDZ_FILE)


LayerNo = Annotated[int, PathParam(ge=0, le=1_000_000, description="the layer baked")]


def _bake(
    request: Request, services: Services, who: Principal, job_id: str, i: int, fmt: str
) -> Response:
    row = succeeded_row(services, who, job_id)
    name = bake_name(i, fmt)
    if name not in row.digests:
        raise ProblemError(
            409, f"job {job_id} was not asked to bake layer {i} as {fmt} (output.bake)"
        )
    media = "image/png" if fmt == "png" else "image/x-exr"
    return file_response(request, services, row, name, media, name)


@router.get(
    "/{job_id}/bake_layer{i}.png",
    response_class=FileResponse,
    operation_id="bake_png",
    summary="Layer i baked into the mesh's UV space (output.bake, DESIGN §14)",
    responses=downloaded(binary("image/png")),
)
def bake_png(job_id: JobId, i: LayerNo, services: Svc, who: Reader, request: Request) -> Response:
    return _bake(request, services, who, job_id, i, "png")


@router.get(
    "/{job_id}/bake_layer{i}.exr",
    response_class=FileResponse,
    operation_id="bake_exr",
    summary="Layer i baked into the mesh's UV space (output.bake, DESIGN §14), as EXR",
    responses=downloaded(binary("image/x-exr")),
)
def bake_exr(job_id: JobId, i: LayerNo, services: Svc, who: Reader, request: Request) -> Response:
    return _bake(request, services, who, job_id, i, "exr")


CompareNo = Annotated[int, PathParam(ge=0, le=999_999, description="a compared frame's index")]


@router.get(
    "/{job_id}/diff_{n}.png",
    response_class=FileResponse,
    operation_id="diff_png",
    summary="Frame n against its expect reference (DESIGN §25): FLIP's error map, or"
    " |a − b| × 16 (abs, psnr); written for each frame expect.references names",
    responses=downloaded(binary("image/png")),
)
def diff_png(job_id: JobId, n: CompareNo, services: Svc, who: Reader, request: Request) -> Response:
    row = succeeded_row(services, who, job_id)
    name = diff_name(n)
    if name not in row.digests:
        raise ProblemError(409, f"job {job_id} compared no frame {n} (expect.references)")
    return file_response(request, services, row, name, "image/png", name)


@router.get(
    "/{job_id}/report.json",
    response_class=FileResponse,
    summary="The report of the render that made the job's files: timings, work counters, GL"
    " renderer, per-layer QA",
    operation_id="report_json",
    responses=downloaded({"application/json": {"schema": {"type": "object"}}}),
)
def report_json(job_id: JobId, services: Svc, who: Reader, request: Request) -> Response:
    return result_file(request, services, who, job_id, "report.json", "application/json")
