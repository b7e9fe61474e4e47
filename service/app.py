"""The composition root (DESIGN §23): the one place that reads settings to choose a back-end,
a result store and an asset store; and the FastAPI app on them: routers, problem responses,
middleware, OpenAPI, lifespan."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fastapi import FastAPI

from service.api import openapi, problems
from service.api.audit import Audit
from service.api.middleware import BodyLimit, RequestLog
from service.api.routes import (
    assets,
    health,
    jobs,
    keys,
    render,
    results,
    sweeps,
    tenants,
    webhooks,
)
from service.backend.embedded.pool import EmbeddedPool
from service.backend.embedded.store import JobStore
from service.backend.protocols import JobQueue
from service.core import logs
from service.core.metrics import Metrics
from service.core.ratelimit import RateLimit
from service.core.settings import Settings
from service.files.space import DiskRoom
from service.files.stores import Stores
from service.jobs.context import Services
from service.webhooks.sender import Sender

if TYPE_CHECKING:
    from service.backend.distributed.store import RedisJobStore

log = logging.getLogger("texgen.app")


def job_store(settings: Settings, room: DiskRoom | None = None) -> JobStore | RedisJobStore:
    """The job store the settings name: Redis with a broker, else the SQLite file under the
    data directory (``texgen serve`` and ``texgen keys`` open the same one)."""
    if settings.broker:
        from service.backend.distributed.store import RedisJobStore

        return RedisJobStore(settings.broker)
    return JobStore(settings.jobs_db, room=room)


def disk_room(settings: Settings, files: Stores) -> DiskRoom:
    """The data directory's room and the local stores' (DESIGN §28); the reserve only where
    the job store is the SQLite file there."""
    local = [Path(s.root) for s in (files.results, files.assets) if s.local]
    mb = 1 << 20
    return DiskRoom(
        settings.data_dir,
        reserve_bytes=0 if settings.broker else settings.disk_reserve_mb * mb,
        min_free_bytes=settings.disk_min_free_mb * mb,
        also=local,
    )


def build_services(settings: Settings) -> Services:
    """The back-end the settings name (Celery on Redis with a broker, else embedded), its
    stores and metrics; not started. The one place that reads settings to choose them."""
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    metrics = Metrics()
    files = Stores.of(settings)
    room = disk_room(settings, files)
    store = job_store(settings, room)
    pool: JobQueue
    if isinstance(store, JobStore):
        pool = EmbeddedPool(settings, store, metrics, files.results)
    else:
        from service.backend.distributed.queue import CeleryQueue

        pool = CeleryQueue(settings, store, metrics, files.results)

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
    return Services(settings, store, files.assets, pool, metrics, files.results, rate, room=room)


PLAYGROUND = Path(__file__).with_name("api") / "playground"


def playground(app: FastAPI) -> None:
    """``GET /``: the playground (DESIGN §16), static files in the package
    (``service/api/playground/``) that talk to the API alone: no CDN, no build step."""
    from fastapi.responses import FileResponse
    from fastapi.staticfiles import StaticFiles

    app.mount("/playground", StaticFiles(directory=PLAYGROUND), name="playground")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(PLAYGROUND / "index.html", media_type="text/html")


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
    routers = (jobs, results, render, sweeps, assets, keys, tenants, webhooks, health)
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
    app.openapi = lambda: openapi.document(app, settings)  # type: ignore[method-assign]
    openapi.offline_docs(app)
    playground(app)
    return app
