"""/v1/webhooks (scope ``webhooks``; DESIGN §19): a tenant's endpoints — create (the secret
shown once), list, get, change, delete, rotate the secret, ping — and their deliveries (the
log, and a retry). Another tenant's endpoint answers as an unknown one."""

from __future__ import annotations

import time
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response
from fastapi import Path as PathParam
from starlette.concurrency import run_in_threadpool

from schemas.webhooks import (
    DELIVERY_ID_PATTERN,
    PING,
    WEBHOOK_ID_PATTERN,
    Delivery,
    DeliveryList,
    Webhook,
    WebhookCreate,
    WebhookCreated,
    WebhookList,
    WebhookPatch,
)
from service.api.auth import Hooks
from service.api.deps import Svc
from service.api.http import read_model
from service.api.openapi import json_body, problems
from service.backend.rows import WebhookCapError
from service.core.errors import ProblemError
from service.webhooks import deliveries, endpoints
from service.webhooks.endpoints import MAX_ENDPOINTS, check_url, enabled, no_webhook, owned

router = APIRouter(prefix="/v1/webhooks", tags=["webhooks"])
WebhookId = Annotated[str, PathParam(pattern=WEBHOOK_ID_PATTERN, description="an endpoint")]
DeliveryId = Annotated[
    str, PathParam(pattern=DELIVERY_ID_PATTERN, description="a delivery (its webhook-id)")
]
CURSOR = r"^[0-9]{1,12}(\.[0-9]{1,20})?~msg_[A-Za-z0-9_-]{22}$"
LOCATION = {"Location": {"schema": {"type": "string"}, "description": "the endpoint's path"}}


def created(row: dict[str, Any], secret: str) -> WebhookCreated:
    return WebhookCreated(**endpoints.endpoint(row).model_dump(), secret=secret)


@router.post(
    "",
    status_code=201,
    response_model=WebhookCreated,
    operation_id="create_webhook",
    summary="A new endpoint for the caller's events: `secret` is in this answer only",
    openapi_extra=json_body("WebhookCreate"),
    responses={201: {"headers": LOCATION}, **problems(409, 413, 415, 422)},
)
async def create_webhook(
    request: Request, response: Response, services: Svc, who: Hooks
) -> WebhookCreated:
    body = await read_model(request, WebhookCreate)
    have = await run_in_threadpool(services.store.list_webhooks, who.tenant)
    if len(have) >= MAX_ENDPOINTS:  # before resolving its host; again as it is stored
        raise ProblemError(409, f"a tenant has at most {MAX_ENDPOINTS} webhook endpoints")
    await check_url(services, body.url)
    row, secret = endpoints.new_endpoint(who.tenant, body, time.time())
    try:  # the cap again, with the insert (concurrent creates: exactly MAX_ENDPOINTS)
        await run_in_threadpool(services.store.put_webhook_within_cap, row, MAX_ENDPOINTS)
    except WebhookCapError:
        raise ProblemError(409, f"a tenant has at most {MAX_ENDPOINTS} webhook endpoints") from None
    response.headers["Location"] = endpoints.webhook_path(row["id"])
    return created(row, secret)


@router.get(
    "",
    response_model=WebhookList,
    operation_id="list_webhooks",
    summary="The caller's endpoints, oldest first; never a secret",
)
def list_webhooks(services: Svc, who: Hooks) -> WebhookList:
    return WebhookList(
        items=[endpoints.endpoint(r) for r in services.store.list_webhooks(who.tenant)]
    )


@router.get(
    "/{webhook_id}",
    response_model=Webhook,
    operation_id="get_webhook",
    summary="One endpoint",
    responses=problems(404),
)
def get_webhook(webhook_id: WebhookId, services: Svc, who: Hooks) -> Webhook:
    return endpoints.endpoint(owned(services, who.tenant, webhook_id))


@router.patch(
    "/{webhook_id}",
    response_model=Webhook,
    operation_id="update_webhook",
    summary="Change an endpoint's URL, events or description, or turn it on or off",
    openapi_extra=json_body("WebhookPatch"),
    responses=problems(404, 413, 415, 422),
)
async def update_webhook(
    webhook_id: WebhookId, request: Request, services: Svc, who: Hooks
) -> Webhook:
    request.state.resource = f"webhook:{webhook_id}"
    body = await read_model(request, WebhookPatch)
    change = body.model_dump(exclude_none=True)
    if "url" in change:
        await check_url(services, change["url"])

    def patched(row: dict[str, Any]) -> dict[str, Any]:
        new = {**row, **change}
        if change.get("enabled") is True:
            new["disabled_reason"] = None
        elif change.get("enabled") is False:
            new["disabled_reason"] = "turned off by the tenant"
        return new

    row = await run_in_threadpool(services.store.update_webhook, who.tenant, webhook_id, patched)
    if row is None:
        raise no_webhook(webhook_id)
    return endpoints.endpoint(row)


@router.delete(
    "/{webhook_id}",
    status_code=204,
    operation_id="delete_webhook",
    summary="Delete an endpoint and its delivery log; nothing more is sent to it",
    responses={204: {"description": "deleted"}, **problems(404)},
)
def delete_webhook(webhook_id: WebhookId, request: Request, services: Svc, who: Hooks) -> Response:
    request.state.resource = f"webhook:{webhook_id}"
    if not services.store.delete_webhook(who.tenant, webhook_id):
        raise no_webhook(webhook_id)
    return Response(status_code=204)


@router.post(
    "/{webhook_id}/rotate",
    response_model=WebhookCreated,
    operation_id="rotate_webhook_secret",
    summary="A new secret (in this answer only); the old one signs too for 24 h, so"
    " `webhook-signature` holds both",
    responses=problems(404),
)
def rotate_webhook_secret(
    webhook_id: WebhookId, request: Request, services: Svc, who: Hooks
) -> WebhookCreated:
    request.state.resource = f"webhook:{webhook_id}"
    secret, now = endpoints.new_secret(), time.time()
    row = services.store.update_webhook(
        who.tenant, webhook_id, lambda r: endpoints.rotated(r, now, secret)
    )
    if row is None:
        raise no_webhook(webhook_id)
    return created(row, secret)


@router.post(
    "/{webhook_id}/ping",
    status_code=202,
    response_model=Delivery,
    operation_id="ping_webhook",
    summary="Send `webhook.ping` (the endpoint as data) now, whatever its events",
    responses=problems(404, 409),
)
def ping_webhook(webhook_id: WebhookId, request: Request, services: Svc, who: Hooks) -> Delivery:
    request.state.resource = f"webhook:{webhook_id}"
    row = enabled(services, who.tenant, webhook_id)
    now = time.time()
    data = endpoints.endpoint(row).model_dump(mode="json", by_alias=True)
    text = deliveries.body(PING, data, now)
    made = deliveries.fan_out([row], PING, endpoints.webhook_path(webhook_id), text, now)
    services.store.add_deliveries(made)
    return deliveries.delivery(made[0])


@router.get(
    "/{webhook_id}/deliveries",
    response_model=DeliveryList,
    operation_id="list_webhook_deliveries",
    summary="The endpoint's deliveries, newest first: status, attempts, the last answer,"
    " the next attempt",
    responses=problems(404),
)
def list_deliveries(
    webhook_id: WebhookId,
    services: Svc,
    who: Hooks,
    limit: Annotated[int, Query(ge=1, le=100)] = 20,
    cursor: Annotated[str | None, Query(pattern=CURSOR, max_length=64)] = None,
) -> DeliveryList:
    owned(services, who.tenant, webhook_id)
    rows, nxt = services.store.deliveries_page(who.tenant, webhook_id, limit, cursor)
    return DeliveryList(items=[deliveries.delivery(r) for r in rows], next_cursor=nxt)


@router.get(
    "/{webhook_id}/deliveries/{delivery_id}",
    response_model=Delivery,
    operation_id="get_webhook_delivery",
    summary="One delivery",
    responses=problems(404),
)
def get_delivery(
    webhook_id: WebhookId, delivery_id: DeliveryId, services: Svc, who: Hooks
) -> Delivery:
    row = services.store.get_delivery(who.tenant, webhook_id, delivery_id)
    if row is None:
        raise ProblemError(404, f"no delivery {delivery_id}")
    return deliveries.delivery(row)


@router.post(
    "/{webhook_id}/deliveries/{delivery_id}/retry",
    status_code=202,
    response_model=Delivery,
    operation_id="retry_webhook_delivery",
    summary="Attempt a delivery again now (the same webhook-id); one under way is left be",
    responses=problems(404, 409),
)
def retry_delivery(
    webhook_id: WebhookId, delivery_id: DeliveryId, request: Request, services: Svc, who: Hooks
) -> Delivery:
    request.state.resource = f"delivery:{delivery_id}"
    enabled(services, who.tenant, webhook_id)
    row = services.store.retry_delivery(who.tenant, webhook_id, delivery_id, time.time())
    if row is None:
        raise ProblemError(404, f"no delivery {delivery_id}")
    return deliveries.delivery(row)
