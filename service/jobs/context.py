"""The services a request reaches, built once (``app.build_services``): settings, the stores,
the queue, metrics, the rate limit. Plain data, no FastAPI (``api.deps`` hands it to the
routes)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from service.backend.protocols import JobQueue, Store
from service.core.metrics import Metrics
from service.core.ratelimit import RateLimit
from service.core.settings import Settings
from service.files.assets import AssetStore
from service.files.results import ResultStore
from service.files.space import DiskRoom


@dataclass
class Services:
    settings: Settings
    store: Store
    assets: AssetStore
    pool: JobQueue
    metrics: Metrics
    results: ResultStore
    rate: RateLimit
    started: float = field(default_factory=time.monotonic)
    closing: bool = False
    room: DiskRoom | None = None  # the data directory's free space (DESIGN §28)
