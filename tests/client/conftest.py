"""A live service per back-end for the client's tests: embedded, and Redis + Celery (the
conformance suite's deployments), with keys and a low rate limit (burst 10, 5 per second),
so the client's patience is exercised by every test. One start-up per back-end."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.queue.conftest import BACKENDS, need_redis
from tests.queue.deploy import CeleryDeployment, Deployment

RATE = {"rate_per_s": 5, "rate_burst": 10}
HOOKS = {"webhook_allow_http": 1, "webhook_retry_s": "0.3,0.3,0.3", "webhook_timeout_s": 2}


@pytest.fixture(scope="module", params=BACKENDS)
def live(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Deployment]:
    if request.param == "celery":
        need_redis()
    cls = CeleryDeployment if request.param == "celery" else Deployment
    root = tmp_path_factory.mktemp(f"client-{request.param}")
    d = cls(root, auth="keys", result_cache=1, queue_capacity=200, **RATE, **HOOKS)
    d.start()
    yield d
    d.stop()


def new_key(live: Deployment, tenant: str, *scopes: str) -> str:
    """A key of ``tenant``'s: made over HTTP with an admin key (one ``texgen keys create``
    per deployment; a process per key would cost seconds each)."""
    admin = getattr(live, "admin_key", None)
    if admin is None:
        admin = live.key("ops", "admin")
        live.admin_key = admin  # type: ignore[attr-defined]
    with live.client(admin) as c:
        for _ in range(60):
            r = c.post("/v1/keys", json={"tenant": tenant, "scopes": list(scopes)})
            if r.status_code != 429:
                break
            time.sleep(float(r.headers.get("retry-after", "1")))
        assert r.status_code == 201, r.text
        return str(r.json()["key"])


def tiny(k: int = 0, **over: Any) -> dict[str, Any]:
    """A tiny scene (a builtin cube, 16², one frame); ``k`` makes it distinct."""
    doc: dict[str, Any] = {
        "mesh": {"builtin": "cube"},
        "textures": {"grid": {"builtin": "checker", "size": 16}},
        "layers": [{"effect": "matrix", "texture": "grid", "scroll_per_s": [0.25, 0]}],
        "base_color": [1, 1, 1 - k / 1000, 1],
        "frames": {"times": [0.0]},
        "output": {"width": 16, "height": 16, "formats": ["png"], "texcoords": "npz"},
    }
    doc.update(over)
    return doc


def patient_get(c: httpx.Client, url: str, **kw: Any) -> httpx.Response:
    """A plain GET that waits out the rate limit's 429s (the direct reference downloads)."""
    for _ in range(60):
        r = c.get(url, **kw)
        if r.status_code != 429:
            return r
        time.sleep(float(r.headers.get("retry-after", "1")))
    raise AssertionError(f"{url}: still 429")


def rate_limited(url: str) -> int:
    """How many 429s the service has answered (its /metrics)."""
    text = httpx.get(f"{url}/metrics", timeout=10).text
    total = 0.0
    for line in text.splitlines():
        if line.startswith("texgen_http_requests_total{") and 'status="429"' in line:
            total += float(line.rsplit(" ", 1)[1])
    return int(total)


def tenant_dir(tmp: Path, name: str) -> Path:
    out = tmp / name
    out.mkdir(parents=True, exist_ok=True)
    return out
