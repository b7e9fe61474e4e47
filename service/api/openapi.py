"""The OpenAPI document: FastAPI's, completed (the Scene schema with this service's limits,
problem+json on every error, the bearer scheme in keys mode), the fragments routes declare
(examples, problems, binary content, download responses), and /docs and /redoc served
offline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from renderer import example_scenes
from schemas import scene_json_schema
from schemas.jobs import Problem, Texcoords
from schemas.sweeps import SweepRequest
from schemas.tenants import KeyCreate, QuotaLimits
from schemas.webhooks import HTTPS_PATTERN, URL_PATTERN, WebhookCreate, WebhookPatch
from service.core.settings import Settings

PROBLEM_REF = {"$ref": "#/components/schemas/Problem"}


DOCS_STATIC = "/static/docs"


AUTH_RESPONSES: dict[str, dict[str, Any]] = {
    "401": {
        "description": "no key, or not a live one (unknown, revoked or expired)",
        "headers": {"WWW-Authenticate": {"schema": {"type": "string"}}},
    },
    "403": {"description": "the key lacks the scope this operation needs"},
    "429": {
        "description": "over the key's rate limit, a quota (type …quota-exceeded) or the"
        " queue's capacity: retry after `Retry-After` seconds",
        "headers": {
            "Retry-After": {"schema": {"type": "integer"}, "description": "seconds"},
            "RateLimit-Policy": {"schema": {"type": "string"}, "description": "IETF draft"},
            "RateLimit": {"schema": {"type": "string"}, "description": "IETF draft"},
        },
    },
}


def _security(doc: dict[str, Any], mode: str) -> None:
    """With keys, every operation a key guards declares the bearer scheme and its 401, 403
    and 429 answers; with auth off (no key is asked for) the document names no scheme."""
    schemes = doc.get("components", {}).get("securitySchemes", {})
    for ops in doc["paths"].values():
        for op in ops.values():
            if "security" not in op:
                continue
            if mode == "off":
                del op["security"]
                continue
            for code, resp in AUTH_RESPONSES.items():
                have = op["responses"].setdefault(code, {"description": resp["description"]})
                have["content"] = {"application/problem+json": {"schema": PROBLEM_REF}}
                if "headers" in resp:
                    have["headers"] = {**resp["headers"], **have.get("headers", {})}
    if mode == "off" and schemes:
        doc["components"].pop("securitySchemes")


def document(app: FastAPI, settings: Settings) -> dict[str, Any]:
    """FastAPI's document, plus the Scene schema with this service's limits as bounds (routes
    read the body themselves, to validate it against those limits), the coordinate export's
    schema, problem+json on every error response, and the bearer scheme in keys mode."""
    if app.openapi_schema:
        return app.openapi_schema
    limits = settings.limits
    doc = get_openapi(
        title=app.title, version=app.version, description=app.description, routes=app.routes
    )
    comps = doc.setdefault("components", {}).setdefault("schemas", {})
    ref = "#/components/schemas/{model}"
    scene = scene_json_schema(limits, ref_template=ref)
    comps.update(scene.pop("$defs", {}))
    comps["Scene"] = scene
    # models a route reads by hand (its openapi_extra names them by $ref)
    for name, model in (
        ("Problem", Problem),
        ("Texcoords", Texcoords),
        ("SweepRequest", SweepRequest),
        ("KeyCreate", KeyCreate),
        ("QuotaLimits", QuotaLimits),
        ("WebhookCreate", WebhookCreate),
        ("WebhookPatch", WebhookPatch),
    ):
        schema = model.model_json_schema(ref_template=ref)
        comps.update(schema.pop("$defs", {}))
        comps[name] = schema
    for name in ("HTTPValidationError", "ValidationError"):
        comps.pop(name, None)
    if not settings.webhook_allow_http:
        _https_only(comps)
    for ops in doc["paths"].values():
        for op in ops.values():
            _operation(op)
    _security(doc, settings.auth_mode)
    app.openapi_schema = doc
    return doc


def _https_only(comps: dict[str, Any]) -> None:
    """The webhook URL's pattern as this service applies it: https only (DESIGN §19)."""
    for name in ("WebhookCreate", "WebhookPatch"):
        url = comps[name]["properties"]["url"]
        for s in (url, *url.get("anyOf", ())):
            if s.get("pattern") == URL_PATTERN:
                s["pattern"] = HTTPS_PATTERN


def _operation(op: dict[str, Any]) -> None:
    """One operation completed: no null parameter, problem+json on every error response, a
    413 where it reads a body and a 422 everywhere."""
    for param in op.get("parameters", []):
        # an optional parameter is absent, never null: no query or header is "null"
        alts = param.get("schema", {}).get("anyOf")
        if alts and {"type": "null"} in alts and len(alts) == 2:
            rest = dict(param["schema"])
            rest.pop("anyOf")
            param["schema"] = {**next(a for a in alts if a != {"type": "null"}), **rest}
    for code, resp in op.get("responses", {}).items():
        if not code.isdigit() or int(code) < 400:
            continue
        content = resp.get("content") or {}
        schema = content.get("application/json", {}).get("schema", {})
        if not content or schema in (
            {},
            {"$ref": "#/components/schemas/HTTPValidationError"},
        ):
            resp["content"] = {"application/problem+json": {"schema": PROBLEM_REF}}
    responses = op.setdefault("responses", {})
    if "413" not in responses and op.get("requestBody"):
        responses["413"] = {
            "description": "the body is over the size limit",
            "content": {"application/problem+json": {"schema": PROBLEM_REF}},
        }
    if "422" not in responses:
        responses["422"] = {
            "description": "invalid parameters",
            "content": {"application/problem+json": {"schema": PROBLEM_REF}},
        }


def offline_docs(app: FastAPI) -> None:
    """/docs (Swagger UI) and /redoc from script and style files shipped in a package
    (fastapi-offline's copies), never from a CDN: they work on a machine that is offline."""
    import fastapi_offline
    from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
    from fastapi.responses import HTMLResponse
    from fastapi.staticfiles import StaticFiles

    static = Path(fastapi_offline.__file__).parent / "static"
    app.mount(DOCS_STATIC, StaticFiles(directory=static), name="docs-static")

    @app.get("/docs", include_in_schema=False)
    def swagger() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url="/openapi.json",
            title=f"{app.title} — API",
            swagger_js_url=f"{DOCS_STATIC}/swagger-ui-bundle.js",
            swagger_css_url=f"{DOCS_STATIC}/swagger-ui.css",
            swagger_favicon_url=f"{DOCS_STATIC}/favicon.png",
        )

    @app.get("/redoc", include_in_schema=False)
    def redoc() -> HTMLResponse:
        return get_redoc_html(
            openapi_url="/openapi.json",
            title=f"{app.title} — API",
            redoc_js_url=f"{DOCS_STATIC}/redoc.standalone.js",
            redoc_favicon_url=f"{DOCS_STATIC}/favicon.png",
            with_google_fonts=False,
        )


def examples() -> dict[str, Any]:
    out = {}
    for name in example_scenes.names():
        text = example_scenes.text(name)
        out[name] = {"summary": f"the {name} example", "value": json.loads(text)}
    return out


def json_body(model: str) -> dict[str, Any]:
    """``openapi_extra`` for a route that reads a JSON body of ``model`` itself."""
    schema = {"$ref": f"#/components/schemas/{model}"}
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": schema}}}}


def scene_body() -> dict[str, Any]:
    return {
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {
                    "schema": {"$ref": "#/components/schemas/Scene"},
                    "examples": examples(),
                }
            },
        }
    }


def problems(*codes: int) -> dict[int | str, dict[str, Any]]:
    """Error responses for the OpenAPI document (their content is set to problem+json)."""
    text = {
        401: "no key, or not a live one (unknown, revoked or expired)",
        403: "the key lacks the scope this needs",
        404: "no such job, frame or asset",
        406: "the Accept header asks for a type this route cannot give",
        409: "the job has not succeeded, was not asked for that output, or has finished and"
        " cannot be cancelled",
        413: "the body is over the size limit",
        415: "the body's content type is not accepted",
        422: "invalid input: `errors` names each field by JSON pointer",
        429: "the queue is full, or a quota (type …quota-exceeded) or the key's rate limit is"
        " reached: retry after `Retry-After` seconds where it is given",
        502: "the job's worker crashed on every attempt",
        503: "no worker is ready, or the service is draining",
        504: "the job did not finish in time; it goes on (see `job_id`)",
        507: "the disk is full (type …insufficient-storage): delete jobs or assets, or retry"
        " after `Retry-After` seconds",
    }
    out: dict[int | str, dict[str, Any]] = {}
    for c in codes:
        entry: dict[str, Any] = {"description": text[c]}
        if c in (429, 503, 507):
            entry["headers"] = {
                "Retry-After": {"schema": {"type": "integer"}, "description": "seconds"}
            }
        out[c] = entry
    return out


ImmutableHeaders: dict[str, Any] = {
    "ETag": {"schema": {"type": "string"}, "description": "the file's sha256, quoted"},
    "Cache-Control": {
        "schema": {"type": "string"},
        "description": "immutable: results never change",
    },
}


OCTET = "application/octet-stream"


BINARY: dict[str, Any] = {"schema": {"type": "string", "format": "binary"}}


def binary(*media: str) -> dict[str, Any]:
    """Binary response content: each media type, then ``application/octet-stream`` (also
    served, with ``Accept: application/octet-stream``), which generated clients that know
    only that binary type (openapi-python-client) keep as bytes."""
    return {**dict.fromkeys(media, BINARY), OCTET: BINARY}


def downloaded(media: dict[str, Any]) -> dict[int | str, dict[str, Any]]:
    """The responses of a result download: the file (with ETag), 304, 404, 409."""
    return {
        200: {"content": media, "headers": ImmutableHeaders},
        304: {
            "description": "If-None-Match matched: the copy you have is current",
            "headers": ImmutableHeaders,
        },
        307: {
            "description": "results in a bucket and TEXGEN_PRESIGN_S set: the file is at a URL"
            " presigned for that many seconds",
            "headers": {"Location": {"schema": {"type": "string"}}},
        },
        **problems(404, 409),
    }
