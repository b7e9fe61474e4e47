from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from service.backend.distributed.store import RedisJobStore
from service.backend.embedded.store import JobStore
from testing.launch import RedisServer
from tests.queue.deploy import REDIS, CeleryDeployment, Deployment

BACKENDS = ["embedded", "celery"]


def need_redis() -> None:
    """Skip without redis-server (a bare pytest), fail in CI (.ci/run sets
    TEXGEN_REQUIRE_REDIS, and `make test` installs it)."""
    if REDIS:
        return
    if os.environ.get("TEXGEN_REQUIRE_REDIS"):
        pytest.fail("redis-server is not installed")
    pytest.skip("redis-server is not installed")


@contextmanager
def job_store(kind: str, root: Path) -> Iterator[Any]:
    """A fresh job store of ``kind`` (``sqlite``, or ``redis``: a private redis-server)."""
    if kind == "sqlite":
        sqlite = JobStore(root / "jobs.sqlite")
        yield sqlite
        sqlite.close()
        return
    need_redis()
    server = RedisServer(root / "redis").start()
    redis_store = RedisJobStore(server.url)
    yield redis_store
    redis_store.close()
    server.stop()


@pytest.fixture(params=BACKENDS)
def deploy(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Callable[..., Deployment]]:
    """A factory: ``deploy(**settings)`` starts the back-end under test with those settings
    (TEXGEN_* names, lower case) and stops it after the test."""
    made: list[Deployment] = []
    if request.param == "celery":
        need_redis()

    def make(**settings: Any) -> Deployment:
        cls = CeleryDeployment if request.param == "celery" else Deployment
        d = cls(tmp_path / f"d{len(made)}", **settings)
        made.append(d)
        return d.start()

    yield make
    for d in made:
        d.stop()
