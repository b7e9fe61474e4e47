"""Webhooks on both back-ends (DESIGN §19), against real receivers on 127.0.0.1 and ::1 only:
every delivery verified with the ``standardwebhooks`` package, retries with one webhook-id,
redirects not followed, timeouts, 410, rotation, restarts, two API processes, and the README's
receiver example run on a real delivery."""

from __future__ import annotations

import contextlib
import io
import itertools
import re
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from standardwebhooks import Webhook as Verifier

from testing.launch import free_port
from testing.receiver import Receiver
from tests.api.conftest import scene
from tests.api.server import wait_for, wait_terminal
from tests.queue.deploy import Deployment

pytestmark = pytest.mark.gl

HOOKS = {"webhook_allow_http": 1, "webhook_retry_s": "0.3,0.3,0.3", "webhook_timeout_s": 1}
EVERY = ["job.started", "job.progress", "job.succeeded", "job.failed", "job.cancelled",
         "sweep.completed"]  # fmt: skip
README = Path(__file__).resolve().parents[2] / "README.md"


@pytest.fixture
def receivers() -> Iterator[Callable[..., Receiver]]:
    made: list[Receiver] = []

    def make(host: str = "127.0.0.1", **kw: Any) -> Receiver:
        r = Receiver(host, **kw).start()
        made.append(r)
        return r

    yield make
    for r in made:
        r.stop()


def hook(c: httpx.Client, url: str, events: list[str]) -> dict[str, Any]:
    r = c.post("/v1/webhooks", json={"url": url, "events": events, "description": "test"})
    assert r.status_code == 201, r.text
    assert r.headers["location"] == f"/v1/webhooks/{r.json()['id']}"
    made: dict[str, Any] = r.json()
    return made


def log_of(c: httpx.Client, webhook_id: str) -> list[dict[str, Any]]:
    r = c.get(f"/v1/webhooks/{webhook_id}/deliveries", params={"limit": 100})
    assert r.status_code == 200, r.text
    items: list[dict[str, Any]] = r.json()["items"]
    return items


def settled(c: httpx.Client, webhook_id: str, delivery_id: str, timeout: float = 30) -> Any:
    def done() -> dict[str, Any] | None:
        d: dict[str, Any] = c.get(f"/v1/webhooks/{webhook_id}/deliveries/{delivery_id}").json()
        return d if d["status"] in ("delivered", "failed") else None

    return wait_for(done, timeout)


def events(r: Receiver, secret: str) -> list[dict[str, Any]]:
    """Every delivery the receiver got, verified (raises on a bad signature)."""
    return [Verifier(secret).verify(g.body, g.headers) for g in r.received()]


def types(r: Receiver, secret: str) -> list[str]:
    return [e["type"] for e in events(r, secret)]


def readme_receiver(secret: str) -> Callable[[bytes, dict[str, str]], int]:
    """The README's receiver example, as written there, with this endpoint's secret."""
    text = README.read_text()
    block = re.search(r"<!-- receiver-example -->\n```python\n(.*?)```", text, re.S)
    assert block, "the README's receiver example is gone"
    code = block.group(1).replace('"whsec_…"', repr(secret))
    scope: dict[str, Any] = {}
    exec(compile(code, "README.md", "exec"), scope)
    fn: Callable[[bytes, dict[str, str]], int] = scope["on_delivery"]
    return fn


def test_job_and_sweep_events_signed_and_verified(
    deploy: Callable[..., Deployment], receivers: Callable[..., Receiver]
) -> None:
    d = deploy(**HOOKS, max_attempts=1)
    r4, r6 = receivers("127.0.0.1"), receivers("::1")
    with d.client() as c:
        every = hook(c, r4.url, EVERY)
        done_only = hook(c, r6.url, ["job.succeeded"])
        job = c.post("/v1/jobs", json=scene(frames={"times": [0.1 * k for k in range(12)]}),
                     headers={"X-Texgen-Fault": "slow"})  # fmt: skip  # 0.25 s a frame
        assert job.status_code == 202, job.text
        final = wait_terminal(c, job.json()["id"])
        assert final["status"] == "succeeded"
        wait_for(lambda: "job.succeeded" in types(r4, every["secret"]), 20)
        wait_for(lambda: types(r6, done_only["secret"]) == ["job.succeeded"], 20)
        got = events(r4, every["secret"])
        kinds = [e["type"] for e in got]
        assert kinds[0] == "job.started" and kinds[-1] == "job.succeeded", kinds
        assert got[0]["data"]["status"] == "running" and got[0]["data"]["id"] == final["id"]
        assert got[-1]["data"] == c.get(f"/v1/jobs/{final['id']}").json()  # as its GET says
        progress = [e for e in got if e["type"] == "job.progress"]
        assert progress, kinds  # 12 frames at 0.25 s: ≥ 3 s of progress, one each 2 s at most
        stamps = [time.mktime(time.strptime(e["timestamp"][:19], "%Y-%m-%dT%H:%M:%S"))
                  for e in progress]  # fmt: skip
        assert len(progress) <= 3 and all(b - a >= 1 for a, b in itertools.pairwise(stamps))
        ids = [g.headers["webhook-id"] for g in r4.received()]
        assert len(set(ids)) == len(ids)  # one id per delivery
        # the README's receiver verifies a real delivery, and refuses a changed one
        on_delivery = readme_receiver(every["secret"])
        last = r4.received()[-1]
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert on_delivery(last.body, last.headers) == 204
        assert final["id"] in out.getvalue() and last.headers["webhook-id"] in out.getvalue()
        assert on_delivery(last.body.replace(b"succeeded", b"failed"), last.headers) == 400

        failed = c.post("/v1/jobs", json=scene(), headers={"X-Texgen-Fault": "crash"})
        assert wait_terminal(c, failed.json()["id"])["status"] == "failed"
        wait_for(lambda: "job.failed" in types(r4, every["secret"]), 20)
        sweep = c.post("/v1/sweeps", json={
            "scene": scene(), "vary": [{"pointer": "/base_color",
                                        "values": [[1, 1, 1, 1], [1, 0, 0, 1]]}]})  # fmt: skip
        assert sweep.status_code == 201, sweep.text
        wait_for(lambda: "sweep.completed" in types(r4, every["secret"]), 60)
        done = [e for e in events(r4, every["secret"]) if e["type"] == "sweep.completed"]
        assert len(done) == 1 and done[0]["data"]["id"] == sweep.json()["id"]
        assert done[0]["data"]["status"] == "succeeded"
        # the receiver has each one before its answer is read back and the row settled
        wait_for(lambda: all(x["status"] == "delivered" for x in log_of(c, every["id"])), 10)
        log = log_of(c, every["id"])
        assert all(x["status"] == "delivered" and x["attempts"] == 1 for x in log), log
        assert {x["resource"] for x in log} >= {f"/v1/jobs/{final['id']}",
                                                f"/v1/sweeps/{sweep.json()['id']}"}  # fmt: skip
        metrics = c.get("/metrics").text
        line = 'texgen_webhook_deliveries_total{event="job.succeeded",outcome="delivered"}'
        assert line in metrics and "texgen_webhook_deliveries_pending 0.0" in metrics
        assert "texgen_webhook_delivery_latency_seconds_count" in metrics


def test_retries_redirects_timeouts_gone_and_rotation(
    deploy: Callable[..., Deployment], receivers: Callable[..., Receiver]
) -> None:
    d = deploy(**HOOKS)
    flaky, moved, hangs, gone = (receivers() for _ in range(4))
    flaky.answers = [500, 500]
    moved.default, gone.default = 302, 410
    moved.answers = ["redirect"] * 4
    hangs.answers = ["hang"] * 4
    with d.client() as c:
        hooks = {name: hook(c, r.url, ["job.succeeded"])
                 for name, r in (("flaky", flaky), ("moved", moved), ("hangs", hangs),
                                 ("gone", gone))}  # fmt: skip
        pings = {name: c.post(f"/v1/webhooks/{h['id']}/ping") for name, h in hooks.items()}
        assert all(p.status_code == 202 for p in pings.values())
        out = {n: settled(c, hooks[n]["id"], p.json()["id"]) for n, p in pings.items()}

        # 500, 500, 200: three attempts of one webhook-id, delivered
        assert out["flaky"]["status"] == "delivered" and out["flaky"]["attempts"] == 3
        assert out["flaky"]["last_status_code"] == 200
        assert [g.headers["webhook-id"] for g in flaky.received()] == [
            pings["flaky"].json()["id"]
        ] * 3
        assert all(e["type"] == "webhook.ping" for e in events(flaky, hooks["flaky"]["secret"]))
        # a 302 is a failure, and never followed
        assert out["moved"]["status"] == "failed" and out["moved"]["attempts"] == 4
        assert out["moved"]["last_status_code"] == 302 and moved.received("/moved") == []
        # a receiver that never answers: each attempt ends at the timeout
        assert out["hangs"]["status"] == "failed" and out["hangs"]["attempts"] == 4
        assert out["hangs"]["last_error"] == "no answer within 1 s"
        # 410 Gone: failed at once, and the endpoint is off
        assert out["gone"]["status"] == "failed" and out["gone"]["attempts"] == 1
        off = c.get(f"/v1/webhooks/{hooks['gone']['id']}").json()
        assert off["enabled"] is False and "410" in off["disabled_reason"]
        assert c.post(f"/v1/webhooks/{hooks['gone']['id']}/ping").status_code == 409
        assert len(flaky.received()[0].body) and len(out["flaky"]["last_response"]) <= 256

        # a manual retry of the failed redirect: the same webhook-id, delivered this time
        moved.default = 200
        again = c.post(f"/v1/webhooks/{hooks['moved']['id']}/deliveries/"
                       f"{pings['moved'].json()['id']}/retry")  # fmt: skip
        assert again.status_code == 202, again.text
        assert settled(c, hooks["moved"]["id"], again.json()["id"])["status"] == "delivered"
        assert {g.headers["webhook-id"] for g in moved.received()} == {pings["moved"].json()["id"]}

        # rotation: for 24 h both secrets sign every delivery
        old = hooks["flaky"]["secret"]
        rotated = c.post(f"/v1/webhooks/{hooks['flaky']['id']}/rotate")
        assert rotated.status_code == 200 and rotated.json()["secret"] != old
        assert rotated.json()["secret_rotated_at"]
        ping = c.post(f"/v1/webhooks/{hooks['flaky']['id']}/ping").json()
        assert settled(c, hooks["flaky"]["id"], ping["id"])["status"] == "delivered"
        last = flaky.received()[-1]
        assert len(last.headers["webhook-signature"].split(" ")) == 2
        for secret in (old, rotated.json()["secret"]):
            assert Verifier(secret).verify(last.body, last.headers)["type"] == "webhook.ping"

        # turned on again, turned off by the tenant: nothing is delivered while off
        on = c.patch(f"/v1/webhooks/{hooks['gone']['id']}", json={"enabled": True})
        assert on.json()["enabled"] is True and on.json()["disabled_reason"] is None
        assert c.patch(f"/v1/webhooks/{hooks['gone']['id']}",
                       json={"url": "http://10.1.2.3/x"}).status_code == 422  # fmt: skip
        assert c.delete(f"/v1/webhooks/{hooks['hangs']['id']}").status_code == 204
        assert c.get(f"/v1/webhooks/{hooks['hangs']['id']}").status_code == 404
        left = {h["id"] for h in c.get("/v1/webhooks").json()["items"]}
        assert left == {hooks[n]["id"] for n in ("flaky", "moved", "gone")}


def test_pending_deliveries_survive_an_api_restart(
    deploy: Callable[..., Deployment], receivers: Callable[..., Receiver]
) -> None:
    port = free_port()  # nothing listens here yet: each attempt is refused
    d = deploy(**{**HOOKS, "webhook_retry_s": ",".join(["0.5"] * 40)})
    with d.client() as c:
        h = hook(c, f"http://127.0.0.1:{port}/hook", ["job.started", "job.succeeded"])
        for _ in range(3):
            c.post(f"/v1/webhooks/{h['id']}/ping")
        job = c.post("/v1/jobs", json=scene())
        wait_terminal(c, job.json()["id"])

        def retried() -> bool:
            log = log_of(c, h["id"])
            return len(log) == 5 and all(x["attempts"] >= 1 for x in log)

        wait_for(retried, 30)
        log = log_of(c, h["id"])
        assert all(x["status"] in ("pending", "delivering") for x in log), log
        assert all("Connect" in (x["last_error"] or "") for x in log if x["status"] == "pending")
    d.api.stop()
    r = Receiver().start(port)  # the receiver comes up on the port the deliveries name
    try:
        d.api.start()
        with d.client() as c:
            wait_for(lambda: all(x["status"] == "delivered" for x in log_of(c, h["id"])), 30)
            time.sleep(1.5)  # a second delivery of any of them would have come by now
            ids = Counter(g.headers["webhook-id"] for g in r.received())
            assert set(ids) == {x["id"] for x in log} and set(ids.values()) == {1}, ids
            assert sorted(types(r, h["secret"])) == sorted(x["type"] for x in log)
    finally:
        r.stop()


@pytest.mark.parametrize("deploy", ["celery"], indirect=True)  # embedded: one API process
def test_two_api_processes_deliver_each_once(
    deploy: Callable[..., Deployment], receivers: Callable[..., Receiver]
) -> None:
    d = deploy(**HOOKS)
    other = d.second_api()  # type: ignore[attr-defined]  # on the same Redis
    r = receivers()
    with d.client() as a, other.client() as b:
        h = hook(a, r.url, ["job.succeeded"])
        made = [(a if k % 2 else b).post(f"/v1/webhooks/{h['id']}/ping") for k in range(40)]
        assert all(m.status_code == 202 for m in made)
        jobs = [a.post("/v1/jobs", json=scene(base_color=[1, 1, 1, k / 10])) for k in range(3)]
        for j in jobs:
            wait_terminal(a, j.json()["id"])
        wait_for(lambda: len(log_of(a, h["id"])) == 43, 30)
        wait_for(lambda: all(x["status"] == "delivered" for x in log_of(b, h["id"])), 60)
        time.sleep(1.0)
        ids = Counter(g.headers["webhook-id"] for g in r.received())
        assert len(ids) == 43 and set(ids.values()) == {1}, ids.most_common(3)
