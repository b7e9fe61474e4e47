"""Pure ASGI middleware: the body-size limit (enforced as the body streams in) and the
request id + one structured log line per request."""

from __future__ import annotations

import json
import logging
import secrets
import time
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.core import logs

log = logging.getLogger("texgen.http")


class BodyTooLargeError(Exception):
    def __init__(self, limit: int) -> None:
        super().__init__(f"the request body exceeds the limit of {limit} bytes")
        self.limit = limit


def _problem_413(limit: int, path: str) -> tuple[dict[str, Any], bytes]:
    body = json.dumps(
        {
            "type": "about:blank",
            "title": "Content Too Large",
            "status": 413,
            "detail": f"the request body exceeds the limit of {limit} bytes",
            "instance": path,
        }
    ).encode()
    start = {
        "type": "http.response.start",
        "status": 413,
        "headers": [
            (b"content-type", b"application/problem+json"),
            (b"content-length", str(len(body)).encode()),
            (b"connection", b"close"),
        ],
    }
    return start, body


class BodyLimit:
    """Refuse a body over ``limit`` bytes: at once when ``Content-Length`` says so, else as
    soon as the streamed (chunked) body passes the limit, before any route parses it."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    too_big = int(value) > self.limit
                except ValueError:
                    too_big = False
                if too_big:
                    start, body = _problem_413(self.limit, scope["path"])
                    await send(start)
                    await send({"type": "http.response.body", "body": body})
                    return
        seen = 0
        started = False

        async def counted() -> Message:
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.limit:
                    raise BodyTooLargeError(self.limit)
            return msg

        async def tracked(msg: Message) -> None:
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, counted, tracked)
        except BodyTooLargeError:
            if started:
                raise
            start, body = _problem_413(self.limit, scope["path"])
            await send(start)
            await send({"type": "http.response.body", "body": body})


class RequestLog:
    """``X-Request-ID`` in (or made up) and out; one JSON log line per request."""

    def __init__(self, app: ASGIApp, on_done: Any = None) -> None:
        self.app, self.on_done = app, on_done

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        rid = None
        for name, value in scope.get("headers", []):
            if name == b"x-request-id":
                rid = value.decode("latin-1")[:128]
        rid = rid or secrets.token_hex(8)
        token = logs.request_id.set(rid)
        status = 500
        t0 = time.perf_counter()

        async def tagged(msg: Message) -> None:
            nonlocal status
            if msg["type"] == "http.response.start":
                status = msg["status"]
                msg.setdefault("headers", [])
                msg["headers"] = [*msg["headers"], (b"x-request-id", rid.encode("latin-1"))]
            await send(msg)

        try:
            await self.app(scope, receive, tagged)
        finally:
            route = scope.get("route")
            path = getattr(route, "path", None) or "unmatched"
            logs.log(
                log,
                logging.INFO,
                "request",
                method=scope["method"],
                path=scope["path"],
                status=status,
                ms=round((time.perf_counter() - t0) * 1e3, 2),
            )
            if self.on_done is not None:
                self.on_done(scope["method"], path, status)
            logs.request_id.reset(token)
