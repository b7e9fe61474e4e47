"""The webhook endpoints' answers to bad input (DESIGN §19): each refusal a 4xx naming the
field by its JSON pointer, secrets never listed, at most 32 endpoints a tenant."""

from __future__ import annotations

import pytest

from service.webhooks.endpoints import MAX_ENDPOINTS
from tests.api.server import Server

pytestmark = pytest.mark.gl

URL = "https://127.0.0.1:9/hook"  # the test server takes loopback receivers only


@pytest.mark.parametrize(
    "body,pointer,words",
    [
        ({"url": URL, "events": ["job.failed", "job.failed"]}, "/events", "at most once"),
        ({"url": URL, "events": []}, "/events", "at least 1"),
        ({"url": URL, "events": ["job.exploded"]}, "/events/0", "job.succeeded"),
        ({"url": "http://127.0.0.1:9/x", "events": ["job.failed"]}, "/url", "https"),
        ({"url": "https://u:p@127.0.0.1/x", "events": ["job.failed"]}, "/url", "password"),
        ({"url": "https://10.0.0.1/x", "events": ["job.failed"]}, "/url", "not in the ranges"),
        ({"url": "https://hooks.example.com/x", "events": ["job.failed"]}, "/url", "names"),
        ({"url": "ftp://127.0.0.1/x", "events": ["job.failed"]}, "/url", "pattern"),
        ({"url": URL, "events": ["job.failed"], "secret": "x"}, "/secret", "Extra"),
        ({"events": ["job.failed"]}, "/url", "required"),
    ],
)
def test_bad_endpoints_name_the_field(
    server: Server, body: dict[str, object], pointer: str, words: str
) -> None:
    with server.client() as c:
        r = c.post("/v1/webhooks", json=body)
    assert r.status_code == 422, r.text
    assert r.headers["content-type"] == "application/problem+json"
    errors = r.json()["errors"]
    assert [e["pointer"] for e in errors] == [pointer], errors
    assert words.lower() in errors[0]["message"].lower(), errors


def test_secrets_shown_once_and_the_endpoint_cap(server: Server) -> None:
    with server.client() as c:
        made = [c.post("/v1/webhooks", json={"url": URL, "events": ["job.failed"]})
                for _ in range(MAX_ENDPOINTS)]  # fmt: skip
        try:
            assert all(m.status_code == 201 for m in made), made[-1].text
            assert all(m.json()["secret"].startswith("whsec_") for m in made)
            over = c.post("/v1/webhooks", json={"url": URL, "events": ["job.failed"]})
            assert over.status_code == 409 and str(MAX_ENDPOINTS) in over.json()["detail"]
            listed = c.get("/v1/webhooks").text
            one = c.get(f"/v1/webhooks/{made[0].json()['id']}").json()
            assert all(m.json()["secret"] not in listed for m in made)
            assert "secret" not in one and one["links"]["deliveries"].endswith("/deliveries")
            bad = c.patch(f"/v1/webhooks/{one['id']}", json={"events": ["job.failed"] * 2})
            assert bad.status_code == 422 and bad.json()["errors"][0]["pointer"] == "/events"
            assert c.get("/v1/webhooks/wh_0000000000000000").status_code == 404
            assert c.get("/v1/webhooks/not-an-id").status_code == 422
        finally:
            for m in made:
                if m.status_code == 201:
                    c.delete(f"/v1/webhooks/{m.json()['id']}")
        assert c.get("/v1/webhooks").json()["items"] == []
