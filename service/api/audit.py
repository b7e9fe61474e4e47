"""The audit (DESIGN §18): every state-changing call a caller made — submit, cancel, delete,
render, sweep, upload, key, quota, webhook — one record ``{time, tenant, key_id, action, resource,
status, request_id}`` in the job store and one JSON log line, whatever its status (a 403 or
a 429 is recorded too; a 401 has no caller to name).

Pure ASGI middleware: it sees the route's template and the response's status, and the caller
that ``auth.caller`` left in the request's state. The resource is what the call made (its
``Location``, or what the route names in ``request.state.resource``), else the path."""

from __future__ import annotations

import logging
import time
from typing import Any

from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.core import logs

log = logging.getLogger("texgen.audit")

ACTIONS = {
    ("POST", "/v1/jobs"): "job.submit",
    ("POST", "/v1/jobs/{job_id}/cancel"): "job.cancel",
    ("DELETE", "/v1/jobs/{job_id}"): "job.delete",
    ("POST", "/v1/render"): "render",
    ("POST", "/v1/sweeps"): "sweep.create",
    ("POST", "/v1/assets"): "asset.upload",
    ("DELETE", "/v1/assets/{asset_id}"): "asset.delete",
    ("POST", "/v1/keys"): "key.create",
    ("DELETE", "/v1/keys/{key_id}"): "key.revoke",
    ("PUT", "/v1/tenants/{tenant}/quota"): "quota.set",
    ("POST", "/v1/webhooks"): "webhook.create",
    ("PATCH", "/v1/webhooks/{webhook_id}"): "webhook.update",
    ("DELETE", "/v1/webhooks/{webhook_id}"): "webhook.delete",
    ("POST", "/v1/webhooks/{webhook_id}/rotate"): "webhook.rotate",
    ("POST", "/v1/webhooks/{webhook_id}/ping"): "webhook.ping",
    ("POST", "/v1/webhooks/{webhook_id}/deliveries/{delivery_id}/retry"): "webhook.retry",
}
"""The state-changing operations by (method, route template); tests/api checks that every
POST, PUT, PATCH and DELETE of the OpenAPI document that changes state is named here."""


class Audit:
    def __init__(self, app: ASGIApp, record: Any) -> None:
        self.app, self.record = app, record

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in ("POST", "PUT", "PATCH", "DELETE"):
            await self.app(scope, receive, send)
            return
        state = scope.setdefault("state", {})
        status, location = 500, None

        async def seen(msg: Message) -> None:
            nonlocal status, location
            if msg["type"] == "http.response.start":
                status = msg["status"]
                for name, value in msg.get("headers", []):
                    if name.lower() == b"location":
                        location = value.decode("latin-1")
            await send(msg)

        try:
            await self.app(scope, receive, seen)
        finally:
            route = getattr(scope.get("route"), "path", None)
            action = ACTIONS.get((scope["method"], route or ""))
            who = state.get("principal")
            if action is not None and who is not None:
                entry = {
                    "time": time.time(),
                    "tenant": who.tenant,
                    "key_id": who.key_id,
                    "action": action,
                    "resource": state.get("resource") or location or scope["path"],
                    "status": status,
                    "request_id": logs.request_id.get(),
                }
                logs.log(log, logging.INFO, "audit", **entry)
                try:
                    await run_in_threadpool(self.record, entry)
                except Exception:  # the store is away: the log line above still has it
                    log.exception("audit record not stored")
