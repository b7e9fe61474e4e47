"""A scene as the service accepts it: parsed against this service's limits, exactly as a
worker will parse it, and checked against what it refers to (the tenant's assets, the bytes
they hold, what this service allows)."""

from __future__ import annotations

from schemas import FieldError, Scene, SceneError, parse_scene_json
from schemas.jobs import ProblemDetail
from service.core.errors import ProblemError, invalid
from service.jobs import fit
from service.jobs.context import Services
from service.jobs.expect import check_references


def parse(body: bytes, services: Services, tenant: str) -> Scene:
    """Validate the body exactly as a worker will (strict JSON, this service's limits), check
    that the assets it names exist, and decode every byte it carries or names."""
    try:
        scene = parse_scene_json(body, services.settings.limits)
    except SceneError as exc:
        raise invalid(exc) from None
    check_scene(scene, services, tenant)
    return scene


def check_scene(
    scene: Scene, services: Services, tenant: str, *, prefix: str = "", cell: str = ""
) -> None:
    """The assets a valid scene names exist and are ``tenant``'s (another tenant's upload is
    answered as no asset), and every byte it carries or names decodes: else a 422 whose
    pointers are ``prefix`` + the scene's (a sweep's cells: ``/scene``)."""
    from renderer.inputs import check_inputs

    where = f"in the cell {cell}: " if cell else ""
    fit.check_fit(scene, services, prefix=prefix, where=where)
    if scene.knobs().software_anisotropy == "driver" and not services.settings.driver_anisotropy:
        raise ProblemError(
            422,
            "the scene asks for the driver's anisotropic filter",
            errors=[
                ProblemDetail(
                    pointer=prefix + "/quality/software_anisotropy",
                    message=f"{where}the driver's anisotropic filter is off on this service:"
                    " on a software rasteriser it costs minutes a frame (an operator whose"
                    " workers have GPUs turns it on: TEXGEN_DRIVER_ANISOTROPY=1)",
                )
            ],
        )
    missing = [
        ProblemDetail(
            pointer=prefix + ptr,
            message=f"{where}no asset {asset_id}: upload it to /v1/assets first",
        )
        for ptr, asset_id in scene.asset_refs()
        if services.store.tenant_asset(tenant, asset_id) is None
        or services.assets.info(asset_id) is None
    ]
    if missing:
        raise ProblemError(422, "the scene names assets that do not exist", errors=missing)
    try:
        check_inputs(scene, services.settings.limits, services.assets.lookup)
    except SceneError as exc:
        raise invalid(
            SceneError([FieldError(prefix + e.pointer, where + e.message) for e in exc.errors])
        ) from None

    def owned(asset_id: str) -> bool:
        return (
            services.store.tenant_asset(tenant, asset_id) is not None
            and services.assets.info(asset_id) is not None
        )

    check_references(scene, owned, services.assets.lookup, prefix=prefix, where=where)
