"""The client against a live service, on both back-ends (see conftest: keys, burst 10 at
5 requests per second)."""

from __future__ import annotations

import asyncio
import json
import types
import typing
from dataclasses import fields
from pathlib import Path
from typing import Any

import httpx
import pytest
from texgen_client import (
    AsyncClient,
    Client,
    ValidationError,
    WebhookVerificationError,
    verify_webhook,
)
from texgen_client.client import STREAM_FAILURES
from texgen_client.models import JSON_NAMES, SCHEMA_MODELS

from testing.receiver import Receiver
from tests.api.server import wait_for
from tests.client.conftest import new_key, patient_get, rate_limited, tiny
from tests.client.proxy import Proxy
from tests.keys import ALL
from tests.queue.deploy import Deployment

pytestmark = pytest.mark.gl


def client_of(live: Deployment, tenant: str) -> Client:
    return Client(live.api.url, new_key(live, tenant, *ALL))


def test_submit_wait_download_and_nothing_twice(live: Deployment, tmp_path: Path) -> None:
    scene = tiny(1, frames={"times": [0.0, 0.5, 1.0]}, output={"width": 16, "height": 16,
                 "formats": ["png", "exr"], "texcoords": "npz"})  # fmt: skip
    with client_of(live, "dl") as c:
        seen: list[tuple[str, int]] = []
        job = c.submit(scene, cache=False)
        final = c.wait(
            job, timeout=60, on_progress=lambda j, e: seen.append((e.event, j.progress.frames_done))
        )
        assert final.status == "succeeded", final
        assert ("progress", 3) in seen or ("succeeded", 3) in seen, seen
        assert [e for e, _ in seen][-1] == "succeeded"
        got = c.download(final, tmp_path / "a")
        names = sorted(p.name for p in got.written)
        frames = [f"frame_{i:04d}.{f}" for i in range(3) for f in ("exr", "png")]
        assert names == [*frames, "report.json", "texcoords.npz"]
        # the reference: plain GETs with another key of the tenant's (its own rate budget)
        other = {"authorization": f"Bearer {new_key(live, 'dl', 'jobs:read')}"}
        with httpx.Client(base_url=live.api.url, headers=other) as raw:
            for url in final.links.outputs():
                direct = patient_get(raw, url)
                assert direct.status_code == 200
                local = next(p for p in got.written if _same(p.name, url))
                assert local.read_bytes() == direct.content, url
        again = c.download(final, tmp_path / "a")
        assert again.written == [] and sorted(p.name for p in again.skipped) == names
        (tmp_path / "a" / "report.json").write_text("{}")  # a changed file is fetched again
        third = c.download(final, tmp_path / "a")
        assert [p.name for p in third.written] == ["report.json"]


def _same(name: str, url: str) -> bool:
    tail = url.rsplit("/", 1)[-1]
    if "/frames/" in url:
        n, fmt = tail.split(".")
        return name == f"frame_{int(n):04d}.{fmt}"
    return name == tail


def test_one_idempotency_key_makes_one_job_sweep_render(live: Deployment) -> None:
    with client_of(live, "idem") as c:
        a = c.submit(tiny(2), idempotency_key="job-1")
        b = c.submit(tiny(2), idempotency_key="job-1")
        assert a.id == b.id
        vary = {"/base_color": [[1, 0, 0, 1], [0, 1, 0, 1]]}
        s1 = c.sweep(tiny(3), vary, idempotency_key="sweep-1")
        s2 = c.sweep(tiny(3), vary, idempotency_key="sweep-1")
        assert s1.id == s2.id
        assert [cell.job.id for cell in s1.cells if cell.job] == [
            cell.job.id for cell in s2.cells if cell.job
        ]
        with pytest.raises(ValidationError, match="Idempotency-Key"):
            c.sweep(tiny(4), vary, idempotency_key="sweep-1")
        png1 = c.render(tiny(5), idempotency_key="render-1")
        png2 = c.render(tiny(5), idempotency_key="render-1")
        assert png1 == png2 and png1.startswith(b"\x89PNG")
        # a render's key is not a job's: the same text names two different requests
        c.render(tiny(6), idempotency_key="job-1")
        jobs = list(c.jobs.list(limit=3))
        # job-1, two sweep cells, render-1 and the last render: five, however many retries
        assert len(jobs) == 5, [j.id for j in jobs]
        assert len({j.id for j in jobs}) == 5


def test_invalid_scene_raises_with_pointers(live: Deployment) -> None:
    with client_of(live, "bad") as c:
        with pytest.raises(ValidationError) as info:
            c.submit(tiny(output={"width": -4, "height": 16}))
        err = info.value
        assert err.status == 422 and err.title
        assert "/output/width" in [e.pointer for e in err.errors]
        assert all(e.message for e in err.errors)


def test_batch_under_the_rate_limit_loses_nothing(live: Deployment) -> None:
    before = rate_limited(live.api.url)
    scenes = [tiny(100 + k) for k in range(60)]
    with client_of(live, "batch") as c:
        results = list(c.batch(scenes, concurrency=8, timeout=120))
        assert sorted(r.index for r in results) == list(range(60))
        assert all(r.ok for r in results), [r.error for r in results if not r.ok][:3]
        ids = {r.job.id for r in results if r.job}
        listed = [j.id for j in c.jobs.list(limit=100)]
    assert len(ids) == 60 and sorted(listed) == sorted(ids)  # none lost, none twice
    assert rate_limited(live.api.url) > before  # the service refused; the caller never saw it


def test_a_refused_scene_in_a_batch_is_a_result(live: Deployment) -> None:
    with client_of(live, "mixed") as c:
        results = sorted(
            c.batch([tiny(7), {"mesh": {}}, tiny(8)], concurrency=2), key=lambda r: r.index
        )
    assert [r.ok for r in results] == [True, False, True]
    assert isinstance(results[1].error, ValidationError) and results[1].job is None


def test_async_client(live: Deployment, tmp_path: Path) -> None:
    key = new_key(live, "async", *ALL)

    async def run() -> tuple[Any, Any, list[Any], list[str]]:
        async with AsyncClient(live.api.url, key) as c:
            job = await c.submit(tiny(9))
            events: list[str] = []
            final = await c.wait(job, timeout=60, on_progress=lambda j, e: events.append(e.event))
            got = await c.download(final, tmp_path)
            results = [r async for r in c.batch([tiny(10), tiny(11), tiny(12)], concurrency=2)]
            listed = [j.id async for j in c.jobs.list(limit=2)]
            return final, got, results, listed + events

    final, got, results, listed = asyncio.run(run())
    assert final.status == "succeeded"
    assert sorted(p.name for p in got.written) == ["frame_0000.png", "report.json", "texcoords.npz"]
    assert sorted(r.index for r in results) == [0, 1, 2] and all(r.ok for r in results)
    assert final.id in listed and "succeeded" in listed


def test_pages_walk_every_job(live: Deployment) -> None:
    with client_of(live, "pages") as c:
        made = [
            c.submit(tiny(200 + k), labels={"shot": "a" if k % 2 else "b"}).id for k in range(5)
        ]
        listed = [j.id for j in c.jobs.list(limit=2)]
        assert listed == made[::-1]  # newest first, every page, nothing twice
        assert [j.id for j in c.jobs.list(limit=1, label="shot:a")] == [made[3], made[1]]


def test_models_match_the_openapi_document(live: Deployment) -> None:
    doc = httpx.get(f"{live.api.url}/openapi.json", timeout=30).json()
    assert "bearer" in json.dumps(doc["components"].get("securitySchemes", {})).lower()
    schemas = doc["components"]["schemas"]
    for name, model in SCHEMA_MODELS.items():
        schema = schemas[name]
        props = schema["properties"]
        hints = typing.get_type_hints(model)
        names = set()
        for f in fields(model):
            if f.name == "raw":
                continue
            json_name = JSON_NAMES.get(f.name, f.name)
            names.add(json_name)
            assert json_name in props, f"{name}.{json_name} is not in the service's schema"
            assert _compatible(hints[f.name], props[json_name], schemas), f"{name}.{json_name}"
        missing = set(schema.get("required", [])) - names
        assert not missing, f"{name}: the client's model lacks required {missing}"


def _compatible(hint: Any, prop: dict[str, Any], schemas: dict[str, Any]) -> bool:
    """Whether a value the schema allows fits the client's annotation."""
    options = prop.get("anyOf") or [prop]
    kinds = {o.get("type") for o in options if "type" in o}
    refs = [o["$ref"].rsplit("/", 1)[-1] for o in options if "$ref" in o]
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    nullable = "null" in kinds
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    base = args[0] if union and len(args) == 1 else hint
    origin = typing.get_origin(base) or base
    if nullable and type(None) not in typing.get_args(hint) and origin not in (list, dict):
        return False  # (a null list or object is read as an empty one)
    items = next((o["items"] for o in options if "items" in o), None)
    if origin is list and items is not None and typing.get_args(base):
        return _compatible(typing.get_args(base)[0], items, schemas)
    if refs:
        target = schemas[refs[0]]
        if "enum" in target:
            return origin is str
        return getattr(base, "__name__", "") in (
            refs[0],
            "ErrorDetail" if refs[0] == "ProblemDetail" else "",
        )
    if "enum" in prop or "const" in prop:
        return origin is str
    if kinds - {"null"} == {"string"}:
        return origin is str
    if kinds - {"null"} == {"integer"}:
        return origin is int
    if kinds - {"null"} == {"number"}:
        return origin in (float, int)
    if kinds - {"null"} == {"array"}:
        return origin is list
    if kinds - {"null"} == {"object"}:
        return origin is dict
    return base is Any


def test_verify_webhook_on_a_real_delivery(live: Deployment) -> None:
    receiver = Receiver().start()
    try:
        with client_of(live, "hooks") as c:
            raw = c._http
            r = raw.post("/v1/webhooks", json={"url": receiver.url, "events": ["job.succeeded"]})
            assert r.status_code == 201, r.text
            hook = r.json()
            job = c.wait(c.submit(tiny(13), cache=False), timeout=60)
            got = wait_for(lambda: receiver.received(), timeout=30)[0]
            event = verify_webhook(got.body, got.headers, hook["secret"])
            assert event["type"] == "job.succeeded" and event["data"]["id"] == job.id
            changed = bytearray(got.body)
            changed[len(changed) // 2] ^= 1
            with pytest.raises(WebhookVerificationError):
                verify_webhook(bytes(changed), got.headers, hook["secret"])
            rotated = raw.post(f"/v1/webhooks/{hook['id']}/rotate").json()
            assert raw.post(f"/v1/webhooks/{hook['id']}/ping").status_code in (200, 202)
            ping = wait_for(lambda: receiver.received()[1:], timeout=30)[0]
            assert " " in ping.headers["webhook-signature"]  # two signatures, one per secret
            for secret in (hook["secret"], rotated["secret"]):
                assert verify_webhook(ping.body, ping.headers, secret)["type"] == "webhook.ping"
            with pytest.raises(WebhookVerificationError):
                verify_webhook(ping.body, ping.headers, "whsec_" + "A" * 43 + "=")
    finally:
        receiver.stop()


def slow_job(live: Deployment, key: str, frames: int = 8) -> str:
    """A job of ``frames`` frames at 0.25 s each (fault injection)."""
    scene = tiny(300 + frames, frames={"count": frames, "fps": 24})
    with live.client(key) as c:
        r = c.post("/v1/jobs", json=scene, headers={"x-texgen-fault": "slow"})
        assert r.status_code == 202, r.text
        return str(r.json()["id"])


@pytest.mark.parametrize("mode", ["cut", "refuse"])
def test_wait_resumes_broken_streams_and_polls_refused_ones(live: Deployment, mode: str) -> None:
    key = new_key(live, f"proxy-{mode}", *ALL)
    job = slow_job(live, key)
    proxy = Proxy(live.api.url, mode)
    try:
        with Client(proxy.url, key) as c:
            ids: list[str | None] = []
            final = c.wait(job, timeout=60, on_progress=lambda j, e: ids.append(e.id))
    finally:
        proxy.stop()
    assert final.status == "succeeded"
    if mode == "cut":  # one event a stream: each reconnect resumes after the last one seen
        assert len(proxy.streams) >= 3 and proxy.streams[0] is None
        resumed = [int(i) for i in proxy.streams[1:] if i is not None]
        # (never backwards; the same point twice only when a 429 sent the request again)
        assert resumed == sorted(resumed) and len(resumed) == len(proxy.streams) - 1
        assert len(set(resumed)) >= 3
        assert len(ids) == len(set(ids))  # no event twice
    else:  # streams never work here: after a few tries the client polls the job
        assert len(proxy.streams) == STREAM_FAILURES
        assert proxy.polls >= 2


class Recording(httpx.HTTPTransport):
    """The client's real transport, noting each request it sends."""

    def __init__(self) -> None:
        super().__init__()
        self.sent: list[tuple[str, str]] = []

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        self.sent.append((request.method, request.url.path))
        return super().handle_request(request)


def test_upload_sends_the_bytes_once(live: Deployment, tmp_path: Path) -> None:
    from tests.api.conftest import png_bytes

    path = tmp_path / "red.png"
    path.write_bytes(png_bytes())
    transport = Recording()
    with Client(live.api.url, new_key(live, "upload", *ALL), transport=transport) as c:
        first = c.upload(path)
        second = c.upload(path)
        assert first == second and len(first) == 64
        posts = [p for m, p in transport.sent if m == "POST"]
        assert posts == ["/v1/assets"]  # the second upload asked, and sent nothing
        scene = tiny(400, textures={"grid": {"asset": first}})
        assert c.wait(c.submit(scene), timeout=60).status == "succeeded"
