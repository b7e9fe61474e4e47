"""What routes get through ``Depends``: the app's services, built once in the lifespan."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Annotated

from fastapi import Depends, Request

from service.assets import AssetStore
from service.backend import JobQueue, Store
from service.metrics import Metrics
from service.ratelimit import RateLimit
from service.results import ResultStore
from service.settings import Settings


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


def get_services(request: Request) -> Services:
    services: Services = request.app.state.services
    return services


Svc = Annotated[Services, Depends(get_services)]
