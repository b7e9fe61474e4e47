"""The FastAPI app: routers, problem responses, middleware, OpenAPI, lifespan."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from schemas import scene_json_schema
from schemas.jobs import Problem, Texcoords
from schemas.sweeps import SweepRequest
from schemas.tenants import KeyCreate, QuotaLimits
from schemas.webhooks import WebhookCreate, WebhookPatch
from service import logs, problems
from service.assets import AssetStore
from service.audit import Audit
from service.backend import JobQueue, Store
from service.deps import Services
from service.metrics import Metrics
from service.middleware import BodyLimit, RequestLog
from service.pool import EmbeddedPool
from service.ratelimit import RateLimit
from service.results import ResultStore
from service.routes import assets, health, jobs, keys, render, sweeps, tenants, webhooks
from service.settings import Settings
from service.store import JobStore
from service.webhook_sender import Sender

log = logging.getLogger("texgen.app")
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


def _openapi(app: FastAPI, settings: Settings) -> dict[str, Any]:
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
    for ops in doc["paths"].values():
        for op in ops.values():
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
    _security(doc, settings.auth_mode)
    app.openapi_schema = doc
    return doc


PLAYGROUND = Path(__file__).with_name("playground")


def playground(app: FastAPI) -> None:
    """``GET /``: the playground (DESIGN §16), static files in the package
    (``service/playground/``) that talk to the API alone: no CDN, no build step."""
    from fastapi.responses import FileResponse
    from fastapi.staticfiles import StaticFiles

    app.mount("/playground", StaticFiles(directory=PLAYGROUND), name="playground")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(PLAYGROUND / "index.html", media_type="text/html")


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


def build_services(settings: Settings) -> Services:
    """The back-end the settings name (Celery on Redis with a broker, else embedded), its
    stores and metrics; not started."""
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    metrics = Metrics()
    results = ResultStore(settings.results_location, settings.s3_endpoint_url)
    assets = AssetStore(settings.assets_location, settings.s3_endpoint_url)
    store: Store
    pool: JobQueue
    if settings.broker:
        from service.celery_backend import CeleryQueue
        from service.redis_store import RedisJobStore

        store = RedisJobStore(settings.broker)
        pool = CeleryQueue(settings, store, metrics, results)
    else:
        sqlite = JobStore(settings.jobs_db)
        store = sqlite
        pool = EmbeddedPool(settings, sqlite, metrics, results)

    def live() -> dict[str, Any]:
        states: dict[str, int] = {}
        for w in pool.workers():
            states[w.state] = states.get(w.state, 0) + 1
        return {
            "jobs": store.counts(),
            "queue_depth": pool.depth(),
            "workers": states,
            "webhooks_pending": store.pending_deliveries(),
        }

    metrics.watch(live)
    # one rate budget per key however many API processes run: Redis when there is a broker
    rate = RateLimit(settings.rate_per_s, settings.rate_burst, settings.broker or "memory://")
    return Services(settings, store, assets, pool, metrics, results, rate)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        services = app.state.services = build_services(settings)
        services.pool.start()
        sender = Sender(services)
        sender.start()
        logs.log(
            log,
            logging.INFO,
            "service started",
            backend="celery" if settings.broker else "embedded",
            workers=settings.workers,
            data_dir=str(settings.data_dir),
            auth=settings.auth_mode,
        )
        try:
            yield
        finally:
            services.closing = True
            await sender.stop()
            services.pool.drain()
            services.store.close()
            logs.log(log, logging.INFO, "service stopped")

    app = FastAPI(
        title="Texgen",
        version="0.1.0",
        description="Texture-coordinate-generation effects rendered on request: texture-matrix "
        "animation, projective texturing and sphere maps. Frames (PNG/EXR) and per-vertex "
        "texture coordinates. Errors are application/problem+json (RFC 9457).",
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
    )
    problems.install(app)
    routers = (jobs, render, sweeps, assets, keys, tenants, webhooks, health)
    for r in routers:
        app.include_router(r.router)

    def count(method: str, route: str, status: int) -> None:
        services = getattr(app.state, "services", None)
        if services is not None:
            services.metrics.requests.labels(method, route, str(status)).inc()

    def audit(entry: dict[str, Any]) -> None:
        app.state.services.store.audit(entry)

    app.add_middleware(Audit, record=audit)
    app.add_middleware(BodyLimit, limit=settings.limits.body_bytes)
    app.add_middleware(RequestLog, on_done=count)
    app.openapi = lambda: _openapi(app, settings)  # type: ignore[method-assign]
    offline_docs(app)
    playground(app)
    return app
