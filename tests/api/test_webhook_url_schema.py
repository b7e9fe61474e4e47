"""The webhook URL's schema states what a schema can (DESIGN §19, §28): ``format: uri``, the
scheme (``https`` unless the service allows http) and a non-empty host, as a ``pattern`` of
the served document; the SSRF guard decides the rest (a user in the URL, the port, where the
host resolves). Checked over every combination of URL parts: the document never refuses a URL
the guard accepts, and what it accepts the guard refuses only for a reason of its own."""

from __future__ import annotations

import itertools
import re

import pytest

from service.core import ssrf
from tests.api.server import Server

pytestmark = pytest.mark.gl

SCHEMES = ["https", "HTTPS", "http", "ftp", "", "https:"]
USERS = ["", "u@", "u:p@", "@"]
HOSTS = ["h.example.com", "127.0.0.1", "[::1]", "", ":80", "h.example.com.", "bad host", "h\\x"]
PORTS = ["", ":443", ":0", ":99999", ":x"]
PATHS = ["", "/", "/a?b=1", "#frag", "/é"]
GUARD_ONLY = ("user or password", "port", "printable ASCII", "does not parse")


def urls() -> list[str]:
    return [
        f"{s}://{u}{h}{p}{q}"
        for s, u, h, p, q in itertools.product(SCHEMES, USERS, HOSTS, PORTS, PATHS)
    ]


def url_schemas(server: Server) -> dict[str, dict[str, object]]:
    with server.client() as c:
        comps = c.get("/openapi.json").json()["components"]["schemas"]
    patch = comps["WebhookPatch"]["properties"]["url"]
    return {
        "WebhookCreate": comps["WebhookCreate"]["properties"]["url"],
        "WebhookPatch": {**patch["anyOf"][0], "format": patch["format"]},
    }


def test_the_document_states_scheme_and_host_and_the_guard_the_rest(server: Server) -> None:
    for name, schema in url_schemas(server).items():
        assert schema["format"] == "uri", name
        pattern = re.compile(str(schema["pattern"]))
        for url in urls():
            try:
                ssrf.parse(url)  # the test server does not allow http
                why = None
            except ssrf.RefusedError as exc:
                why = str(exc)
            matched = pattern.search(url) is not None
            if why is None:
                assert matched, (name, url)
            elif matched:
                assert any(w in why for w in GUARD_ONLY), (name, url, why)


def test_what_the_document_refuses_is_a_422_at_url(server: Server) -> None:
    pattern = re.compile(str(url_schemas(server)["WebhookCreate"]["pattern"]))
    refused = [u for u in urls() if not pattern.search(u)][::37]
    assert len(refused) > 10
    with server.client() as c:
        for url in refused:
            r = c.post("/v1/webhooks", json={"url": url, "events": ["job.failed"]})
            assert r.status_code == 422, (url, r.text)
            assert [e["pointer"] for e in r.json()["errors"]] == ["/url"], url
