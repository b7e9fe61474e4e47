"""/v1/assets: upload a mesh or image once, refer to it by id (its sha256)."""

from __future__ import annotations

import hashlib
import time
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request, Response
from fastapi import Path as PathParam
from fastapi.responses import FileResponse
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile
from starlette.exceptions import HTTPException

from schemas.jobs import Asset, ProblemDetail
from schemas.mesh import MESH_FORMATS
from service.api.auth import Reader, Uploader
from service.api.deps import Svc
from service.api.http import streamed
from service.api.openapi import BINARY, problems
from service.core.errors import ProblemError
from service.files.assets import ASSET_MEDIA, MESH_MEDIA, OTHER_MEDIA, sniff_image
from service.jobs import quotas
from service.jobs.context import Services

router = APIRouter(prefix="/v1/assets", tags=["assets"])
AssetId = Annotated[str, PathParam(pattern=r"^[0-9a-f]{64}$", description="sha256, hex")]
MeshFormat = Literal["obj", "glb", "gltf", "ply", "stl", "off"]


@router.post(
    "",
    status_code=201,
    response_model=Asset,
    summary="Upload a mesh (give format) or a PNG/JPEG/EXR image: raw body or multipart 'file'."
    " Any bytes are stored; a scene that names an asset whose bytes do not decode is a 422",
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/octet-stream": BINARY,
                "multipart/form-data": {
                    "schema": {
                        "type": "object",
                        "properties": {"file": {"type": "string", "format": "binary"}},
                        "required": ["file"],
                    }
                },
            },
        }
    },
    responses={
        200: {"model": Asset, "description": "already stored"},
        201: {"headers": {"Location": {"schema": {"type": "string"}}}},
        **problems(413, 415, 422, 429, 507),
    },
)
async def upload(
    request: Request,
    response: Response,
    services: Svc,
    who: Uploader,
    format: Annotated[
        MeshFormat | None, Query(description="the mesh file's format; omit for an image")
    ] = None,
) -> Asset:
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    fmt: str | None = format
    if ctype == "multipart/form-data":
        try:
            form = await request.form(max_files=1, max_fields=16)
        except HTTPException as exc:  # starlette's multipart parser: a malformed body
            raise ProblemError(
                422,
                f"the multipart body could not be read: {exc.detail}",
                errors=[ProblemDetail(pointer="", message=str(exc.detail))],
            ) from None
        try:
            file = form.get("file")
            if not isinstance(file, UploadFile):
                raise ProblemError(
                    422,
                    "the multipart body needs a file field named 'file'",
                    errors=[ProblemDetail(pointer="/file", message="required")],
                )
            data = await file.read()
            name = (file.filename or "").lower()
            ext = name.rsplit(".", 1)[-1] if "." in name else ""
            if fmt is None and ext in MESH_FORMATS:
                fmt = ext
        finally:
            await form.close()
    elif ctype in ("", "application/x-www-form-urlencoded"):
        raise ProblemError(415, "send the file as the raw body or as multipart/form-data")
    else:
        data = await request.body()
    # An asset is a content-addressed blob: any bytes are stored. Whether they decode is
    # checked where a scene names them (a 422 with that pointer), as for inline data.
    if not data:
        raise ProblemError(
            422,
            "the asset is empty: 0 bytes are no mesh or image",
            errors=[ProblemDetail(pointer="", message="0 bytes")],
        )
    media = MESH_MEDIA[fmt] if fmt is not None else sniff_image(data) or OTHER_MEDIA
    asset, new = await run_in_threadpool(_store, services, who.tenant, data, media, fmt)
    response.status_code = 201 if new else 200
    response.headers["Location"] = f"/v1/assets/{asset.id}"
    return asset


def _store(
    services: Services, tenant: str, data: bytes, media: str, fmt: str | None
) -> tuple[Asset, bool]:
    """Bytes are stored once for every tenant; what a tenant sees is its own upload, as it
    described it (§18): another tenant's media type, or that it stored the bytes, never."""
    asset_id = hashlib.sha256(data).hexdigest()
    mine = services.store.tenant_asset(tenant, asset_id)
    if mine is not None:
        return Asset.model_validate(mine), False
    quotas.check_upload(services, tenant, len(data))
    asset, _ = services.assets.put(data, media_type=media, fmt=fmt)
    new = services.store.own_asset(tenant, asset.model_dump(mode="json"), time.time())
    return asset, new


@router.get(
    "/{asset_id}",
    response_class=FileResponse,
    summary="The asset's bytes",
    responses={
        200: {
            "content": dict.fromkeys(ASSET_MEDIA, BINARY),
            "description": "the bytes, as the media type they were uploaded as",
        },
        **problems(404),
    },
)
def download(asset_id: AssetId, services: Svc, who: Reader) -> Response:
    mine = services.store.tenant_asset(who.tenant, asset_id)
    if mine is None or services.assets.info(asset_id) is None:
        raise ProblemError(404, f"no asset {asset_id}")
    media = str(mine["media_type"])  # as this tenant uploaded it
    path = services.assets.local_path(asset_id)
    if path is not None:
        return FileResponse(path, media_type=media)
    return streamed(lambda: services.assets.open(asset_id), media, {})


@router.delete(
    "/{asset_id}",
    status_code=204,
    operation_id="delete_asset",
    summary="Forget the caller's upload (its stored bytes count no more); the bytes go when no"
    " tenant has them. A scene naming it is then a 422",
    responses={204: {"description": "deleted"}, **problems(404)},
)
def delete(asset_id: AssetId, services: Svc, who: Uploader) -> Response:
    left = services.store.disown_asset(who.tenant, asset_id)
    if left is None:
        raise ProblemError(404, f"no asset {asset_id}")
    if left == 0:
        services.assets.remove(asset_id)
    return Response(status_code=204)
