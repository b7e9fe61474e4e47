"""Tenants on the embedded back-end (DESIGN §18): keys and their lifecycle, scopes, who owns
what (a cross-tenant matrix built from the OpenAPI document itself), the cache and assets per
tenant, quotas, the rate limit's answer, the job list, the audit, and secrets kept out of
every log, metric, row and record."""

from __future__ import annotations

import json
import re
import secrets
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from schemas.tenants import SCOPES
from service.core.settings import Settings
from tests.api.conftest import png_bytes, scene
from tests.api.server import Server, free_port, wait_for, wait_terminal
from tests.keys import ALL, bearer, create_key

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def keyed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server with keys, result cache on, a generous rate (the matrix is many calls)."""
    srv = Server(
        tmp_path_factory.mktemp("keyed"),
        workers=2,
        auth="keys",
        webhook_allow_http=1,
        rate_per_s=1000,
        rate_burst=2000,
        queue_capacity=64,
    ).start()
    yield srv
    srv.stop()


def store_of(srv: Server) -> list[str]:
    return ["--data-dir", str(srv.data_dir)]


@pytest.fixture(scope="module")
def keys(keyed: Server) -> dict[str, dict[str, Any]]:
    """Keys of tenants alpha and bravo (every scope but admin), a reader of alpha, and an
    admin."""
    return {
        "a": create_key(store_of(keyed), "alpha", *ALL),
        "b": create_key(store_of(keyed), "bravo", *ALL),
        "a_reader": create_key(store_of(keyed), "alpha", "jobs:read"),
        "admin": create_key(store_of(keyed), "ops", "admin"),
    }


def client(srv: Server, key: dict[str, Any] | str | None) -> httpx.Client:
    token = key["key"] if isinstance(key, dict) else key
    return srv.client(headers=bearer(token) if token else {})


# ---------------------------------------------------------------------------- modes and keys


@pytest.mark.parametrize(
    ("host", "mode"),
    [("127.0.0.1", "off"), ("::1", "off"), ("localhost", "off"), ("127.0.0.2", "off"),
     ("0.0.0.0", "keys"), ("::", "keys"), ("192.168.1.5", "keys"), ("example.org", "keys")],
)  # fmt: skip
def test_auth_defaults_to_keys_off_loopback(host: str, mode: str) -> None:
    assert Settings(host=host).auth_mode == mode
    assert Settings(host=host, auth="off").auth_mode == "off"


def test_a_public_bind_without_auth_starts_with_keys(tmp_path: Path) -> None:
    """``texgen serve --host 0.0.0.0`` (no --auth): /v1 answers 401; asked from loopback."""
    port = free_port()
    cmd = [sys.executable, "-m", "service.cli", "serve", "--host", "0.0.0.0", "--port", str(port)]
    cmd += ["--workers", "1", "--data-dir", str(tmp_path)]
    with (tmp_path / "log").open("wb") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    try:
        url = f"http://127.0.0.1:{port}"

        def up() -> httpx.Response | None:
            try:
                return httpx.get(url + "/healthz", timeout=1)
            except httpx.TransportError:
                return None

        assert wait_for(up, timeout=60).json() == {"status": "ok", "auth": "keys"}
        r = httpx.get(url + "/v1/jobs", timeout=5)
        assert r.status_code == 401
        assert r.headers["www-authenticate"] == "Bearer"
    finally:
        proc.terminate()
        proc.wait(30)


def test_key_lifecycle(keyed: Server, keys: dict[str, dict[str, Any]]) -> None:
    """Create (CLI and HTTP), use, revoke — at once — and expire; one 401 for every kind of
    bad key, and a real key id with a wrong secret is one of them."""
    with client(keyed, keys["admin"]) as admin:
        r = admin.post("/v1/keys", json={"tenant": "c", "scopes": ["jobs:read"]})
        assert r.status_code == 201, r.text
        made = r.json()
        assert re.fullmatch(r"tg_[0-9a-f]{12}_[A-Za-z0-9_-]{43}", made["key"])
        assert made["key"].startswith(f"tg_{made['id']}_")
        listed = admin.get("/v1/keys").json()["items"]
        assert {k["id"] for k in listed} >= {made["id"], keys["a"]["id"]}
        assert all("key" not in k and "secret" not in json.dumps(k) for k in listed)
    with client(keyed, made) as c:
        assert c.get("/v1/jobs").status_code == 200
    bad: list[str | None] = [
        None,  # no header
        "tg_000000000000_" + secrets.token_urlsafe(32),  # unknown id
        f"tg_{made['id']}_" + secrets.token_urlsafe(32),  # a real id, a wrong secret
        "not a key",
    ]
    with client(keyed, keys["admin"]) as admin:
        assert admin.delete(f"/v1/keys/{made['id']}").status_code == 204
        assert admin.delete("/v1/keys/0123456789ab").status_code == 404
        assert admin.delete(f"/v1/keys/{keys['admin']['id']}").status_code == 409  # itself
    bad.append(made["key"])  # revoked: refused at once
    short = create_key(store_of(keyed), "c", "jobs:read", expires_days=2 / 86400)  # 2 s
    with client(keyed, short) as c:
        assert c.get("/v1/jobs").status_code == 200
    time.sleep(2.2)
    bad.append(short["key"])  # expired
    answers = []
    for key in bad:
        with client(keyed, key) as c:
            r = c.get("/v1/jobs")
        assert r.status_code == 401, (key, r.text)
        assert r.headers["www-authenticate"] == "Bearer"
        answers.append(r.json())
    assert all(a == answers[0] for a in answers)  # one message for all of them
    with httpx.Client(base_url=keyed.url) as c:  # a Basic header is no key either
        assert c.get("/v1/jobs", auth=("a", "b")).status_code == 401


def test_scopes(keyed: Server, keys: dict[str, dict[str, Any]]) -> None:
    with client(keyed, keys["a_reader"]) as c:
        r = c.post("/v1/jobs", json=scene())
        assert r.status_code == 403
        assert "jobs:write" in r.json()["detail"]
        r = c.post("/v1/assets", content=png_bytes(), headers={"content-type": "image/png"})
        assert r.status_code == 403 and "assets:write" in r.json()["detail"]
        assert c.get("/v1/keys").status_code == 403
        assert "admin" in c.get("/v1/keys").json()["detail"]
        assert c.get("/v1/jobs").status_code == 200
    with client(keyed, keys["a"]) as c:
        r = c.put("/v1/tenants/a/quota", json={"queued_jobs": 1000})
        assert r.status_code == 403 and "admin" in r.json()["detail"]


# ---------------------------------------------------------------------------- ownership

ID_PARAMS = {  # every path parameter of the API: A's value, and an unknown one like it
    "job_id": ("job", lambda: secrets.token_urlsafe(12)),
    "sweep_id": ("sweep", lambda: secrets.token_urlsafe(12)),
    "asset_id": ("asset", lambda: secrets.token_hex(32)),
    "key_id": ("key", lambda: secrets.token_hex(6)),
    "tenant": ("tenant", lambda: "zz-" + secrets.token_hex(4)),
    "webhook_id": ("webhook", lambda: "wh_" + secrets.token_urlsafe(12)),
    "delivery_id": ("delivery", lambda: "msg_" + secrets.token_urlsafe(16)),
}
INDEX_PARAMS = {"n": "0", "i": "0"}  # a frame, a layer: the same for both calls


@pytest.fixture(scope="module")
def owned(keyed: Server, keys: dict[str, dict[str, Any]]) -> dict[str, str]:
    """Tenant a's resources: a succeeded job with every kind of file, a sweep, an asset."""
    with client(keyed, keys["a"]) as c:
        asset = c.post("/v1/assets", content=png_bytes(), headers={"content-type": "image/png"})
        assert asset.status_code == 201, asset.text
        doc = scene(
            textures={"grid": {"asset": asset.json()["id"]}},
            output={"width": 32, "height": 32, "formats": ["png", "exr", "webp", "gif", "glb"],
                    "texcoords": "npz", "bake": [{"layer": 0, "size": 16}]},
            report={"mask": True},
        )  # fmt: skip
        r = c.post("/v1/jobs", json=doc)
        assert r.status_code == 202, r.text
        job = wait_terminal(c, r.json()["id"])
        assert job["status"] == "succeeded", job
        sweep = c.post(
            "/v1/sweeps",
            json={"scene": scene(), "vary": [{"pointer": "/base_color", "values": [[1, 1, 1, 1]]}]},
        )
        assert sweep.status_code == 201, sweep.text
        # an endpoint on a loopback port nothing listens on: its ping waits to be retried
        hook = c.post("/v1/webhooks", json={"url": f"http://127.0.0.1:{free_port()}/h",
                                            "events": ["job.succeeded"]})  # fmt: skip
        assert hook.status_code == 201, hook.text
        ping = c.post(f"/v1/webhooks/{hook.json()['id']}/ping")
        assert ping.status_code == 202, ping.text
    return {
        "webhook": hook.json()["id"],
        "delivery": ping.json()["id"],
        "job": job["id"],
        "sweep": sweep.json()["id"],
        "asset": asset.json()["id"],
        "key": keys["a"]["id"],
        "tenant": "alpha",
    }


def operations(doc: dict[str, Any]) -> list[tuple[str, str, list[str]]]:
    """(method, path template, its id parameters) of every operation with an id in its path."""
    out = []
    for path, ops in doc["paths"].items():
        names = re.findall(r"\{([^}]+)\}", path)
        ids = [n for n in names if n not in INDEX_PARAMS]
        if not ids:
            continue
        unknown = [n for n in names if n not in ID_PARAMS and n not in INDEX_PARAMS]
        assert not unknown, f"{path}: add {unknown} to the cross-tenant matrix"
        out += [(method.upper(), path, ids) for method in ops]
    return out


def call(c: httpx.Client, method: str, path: str) -> httpx.Response:
    body = {"json": {}} if method in ("PUT", "PATCH", "POST") else {}
    return c.request(method, path, **body)  # type: ignore[arg-type]


def fill(path: str, values: dict[str, str]) -> str:
    for name, value in {**values, **INDEX_PARAMS}.items():
        path = path.replace("{" + name + "}", value)
    return path


def test_cross_tenant_matrix(
    keyed: Server, keys: dict[str, dict[str, Any]], owned: dict[str, str]
) -> None:
    """For every operation with an id in its path (read from the OpenAPI document, so a new
    route is in the matrix by itself), tenant b on a's resource gets exactly the answer of an
    unknown id — status and body, the id aside — and a's resources are unchanged after."""
    with client(keyed, keys["b"]) as b:
        ops = operations(b.get("/openapi.json").json())
        assert len(ops) >= 20
        for method, template, ids in ops:
            mine = {n: owned[ID_PARAMS[n][0]] for n in ids}
            other = {n: ID_PARAMS[n][1]() for n in ids}
            got = call(b, method, fill(template, mine))
            want = call(b, method, fill(template, other))
            assert got.status_code == want.status_code, (method, template, got.text)
            assert got.status_code in (403, 404), (method, template, got.status_code)
            text = got.text
            for n in ids:
                text = text.replace(mine[n], other[n])
            assert json.loads(text) == want.json(), (method, template)
    with client(keyed, keys["a"]) as a:
        assert a.get(f"/v1/jobs/{owned['job']}").json()["status"] == "succeeded"
        assert a.get(f"/v1/jobs/{owned['job']}/frames/0.png").status_code == 200
        assert a.get(f"/v1/sweeps/{owned['sweep']}").status_code == 200
        assert a.get(f"/v1/assets/{owned['asset']}").status_code == 200
        hook = a.get(f"/v1/webhooks/{owned['webhook']}")
        assert hook.status_code == 200 and hook.json()["enabled"]
        log = a.get(f"/v1/webhooks/{owned['webhook']}/deliveries").json()["items"]
        assert owned["delivery"] in [d["id"] for d in log]
    assert len(ops) == len({(m, t) for m, t, _ in ops})


def test_cache_is_per_tenant(keyed: Server, keys: dict[str, dict[str, Any]]) -> None:
    doc = scene(base_color=[1, 1, 1, 0.123])
    with client(keyed, keys["a"]) as a, client(keyed, keys["b"]) as b:
        first = wait_terminal(a, a.post("/v1/jobs", json=doc).json()["id"])
        assert first["status"] == "succeeded"
        frame = a.get(first["links"]["frames"][0])  # a tenant's file: no shared cache keeps it
        assert frame.headers["cache-control"].startswith("private,")
        assert frame.headers["vary"] == "Authorization"
        again = a.post("/v1/jobs", json=doc)
        assert again.status_code == 201 and again.json()["cached_from"] == first["id"]
        theirs = b.post("/v1/jobs", json=doc)
        assert theirs.status_code == 202, theirs.text  # rendered, not answered from a's
        assert theirs.json()["cached_from"] is None
        done = wait_terminal(b, theirs.json()["id"])
        assert done["work"]["frames_rendered"] == 2
        assert done["cached_from"] is None


def test_assets_are_per_tenant(
    keyed: Server, keys: dict[str, dict[str, Any]], owned: dict[str, str]
) -> None:
    asset = owned["asset"]
    doc = scene(textures={"grid": {"asset": asset}})
    with client(keyed, keys["b"]) as b:
        r = b.get(f"/v1/assets/{asset}")
        unknown = b.get(f"/v1/assets/{'0' * 64}")
        assert r.status_code == unknown.status_code == 404
        assert r.json()["detail"].replace(asset, "0" * 64) == unknown.json()["detail"]
        r = b.post("/v1/jobs", json=doc)
        assert r.status_code == 422
        assert [e["pointer"] for e in r.json()["errors"]] == ["/textures/grid/asset"]
        # b uploads the same bytes as a mesh: its own description comes back, never a's
        up = b.post("/v1/assets", params={"format": "obj"}, content=png_bytes(),
                    headers={"content-type": "application/octet-stream"})  # fmt: skip
        assert up.status_code == 201  # b's first upload of those bytes, stored once below
        assert up.json()["id"] == asset and up.json()["kind"] == "mesh"
        assert b.get(f"/v1/assets/{asset}").headers["content-type"] == "model/obj"
        with client(keyed, keys["a"]) as a:
            assert a.get(f"/v1/assets/{asset}").headers["content-type"] == "image/png"
        assert b.post("/v1/jobs", json=doc).status_code == 202
        # b forgets its upload: gone for b (404, and 422 in a scene), still a's
        assert b.delete(f"/v1/assets/{asset}").status_code == 204
        assert b.delete(f"/v1/assets/{asset}").status_code == 404
        assert b.get(f"/v1/assets/{asset}").status_code == 404
        assert b.post("/v1/jobs", json=doc).status_code == 422
        with client(keyed, keys["a"]) as a:
            assert a.get(f"/v1/assets/{asset}").content == png_bytes()
        empty = b.post("/v1/assets", content=b"", headers={"content-type": "image/png"})
        assert empty.status_code == 422


# ---------------------------------------------------------------------------- quotas


def test_quotas(keyed: Server, keys: dict[str, dict[str, Any]]) -> None:
    """Each quota as a 429 problem naming it; GET /v1/quota moves with use."""
    q = create_key(store_of(keyed), "q", *ALL)
    with client(keyed, keys["admin"]) as admin, client(keyed, q) as c:
        before = c.get("/v1/quota").json()
        assert before["tenant"] == "q"
        assert before["usage"] == {
            "running_jobs": 0, "queued_jobs": 0, "work_pixels_24h": 0, "stored_bytes": 0,
        }  # fmt: skip
        job = wait_terminal(c, c.post("/v1/jobs", json=scene()).json()["id"])
        used = c.get("/v1/quota").json()["usage"]
        assert used["work_pixels_24h"] == 2 * 32 * 32  # 2 frames of 32²
        stored = used["stored_bytes"]
        assert stored > 0
        files = sum(
            len(c.get(u).content) for u in [*job["links"]["frames"], job["links"]["texcoords"],
                                            job["links"]["report"]]
        )  # fmt: skip
        assert stored >= files

        # work pixels per 24 h: the next 2048-pixel job does not fit, and waiting helps
        r = admin.put("/v1/tenants/q/quota", json={"work_pixels_24h": 3000})
        assert r.status_code == 200 and r.json()["limits"]["work_pixels_24h"] == 3000
        r = c.post("/v1/jobs", json=scene(base_color=[1, 0, 0, 1]))
        assert r.status_code == 429, r.text
        assert r.json()["type"].endswith("quota-exceeded")
        assert r.json()["quota"] == "work_pixels_24h"
        assert 86000 < int(r.headers["retry-after"]) <= 86400
        # a cache hit costs no work: still answered (its files count as the tenant's, too)
        hit = c.post("/v1/jobs", json=scene())
        assert hit.status_code == 201
        # one job over the quota on its own: waiting cannot help, no Retry-After
        admin.put("/v1/tenants/q/quota", json={"work_pixels_24h": 100})
        r = c.post("/v1/jobs", json=scene(base_color=[0, 1, 0, 1]))
        assert r.status_code == 429 and "retry-after" not in r.headers

        # queued jobs
        admin.put("/v1/tenants/q/quota", json={"queued_jobs": 0})
        r = c.post("/v1/jobs", json=scene(base_color=[0, 0, 1, 1]))
        assert r.status_code == 429 and r.json()["quota"] == "queued_jobs"
        assert int(r.headers["retry-after"]) >= 1

        # stored bytes: at the quota, no upload and no new job
        stored = c.get("/v1/quota").json()["usage"]["stored_bytes"]
        assert stored == 2 * used["stored_bytes"]
        admin.put("/v1/tenants/q/quota", json={"stored_bytes": stored + 10})
        r = c.post("/v1/assets", content=png_bytes(), headers={"content-type": "image/png"})
        assert r.status_code == 429 and r.json()["quota"] == "stored_bytes"
        admin.put("/v1/tenants/q/quota", json={"stored_bytes": stored})
        r = c.post("/v1/jobs", json=scene(base_color=[0, 0, 0, 1]))
        assert r.status_code == 429 and r.json()["quota"] == "stored_bytes"

        # deleting frees what it stored; nulls go back to the defaults (none here)
        assert c.delete(f"/v1/jobs/{job['id']}").status_code == 204
        assert c.get("/v1/quota").json()["usage"]["stored_bytes"] == stored // 2
        assert c.delete(f"/v1/jobs/{hit.json()['id']}").status_code == 204
        assert c.get("/v1/quota").json()["usage"]["stored_bytes"] == 0
        admin.put("/v1/tenants/q/quota", json={})
        assert c.get("/v1/quota").json()["limits"] == {
            "running_jobs": None, "queued_jobs": None, "work_pixels_24h": None,
            "stored_bytes": None,
        }  # fmt: skip
        bad = admin.put("/v1/tenants/q/quota", json={"queued_jobs": -1, "stored_bytes": "x"})
        assert bad.status_code == 422
        assert {e["pointer"] for e in bad.json()["errors"]} == {"/queued_jobs", "/stored_bytes"}
        dup = admin.put(
            "/v1/tenants/q/quota",
            content=b'{"queued_jobs": 1, "queued_jobs": 2}',
            headers={"content-type": "application/json"},
        )
        assert dup.status_code == 422 and dup.json()["errors"][0]["pointer"] == "/queued_jobs"


def test_running_quota_holds_jobs_in_the_queue(
    keyed: Server, keys: dict[str, dict[str, Any]]
) -> None:
    """A tenant at its running-jobs quota waits in the queue: with 1, never 2 at once."""
    r1 = create_key(store_of(keyed), "r1", *ALL)
    with client(keyed, keys["admin"]) as admin, client(keyed, r1) as c:
        admin.put("/v1/tenants/r1/quota", json={"running_jobs": 1})
        ids = [
            c.post(
                "/v1/jobs", json=scene(frames={"count": 6, "fps": 8}, base_color=[1, 1, 1, k / 8])
            ).json()["id"]
            for k in range(3)
        ]
        most = 0
        while True:
            usage = c.get("/v1/quota").json()["usage"]
            most = max(most, usage["running_jobs"])
            if usage["running_jobs"] + usage["queued_jobs"] == 0:
                break
            time.sleep(0.02)
        assert most == 1
        jobs = [c.get(f"/v1/jobs/{i}").json() for i in ids]
        assert all(j["status"] == "succeeded" for j in jobs)
        spans = sorted((j["started_at"], j["finished_at"]) for j in jobs)
        assert all(spans[k][1] <= spans[k + 1][0] for k in range(2))  # one after another


# ---------------------------------------------------------------------------- rate, lists, audit


def test_rate_limit_answer(tmp_path: Path) -> None:
    """Over the key's budget: 429 with Retry-After and the IETF draft's fields."""
    srv = Server(tmp_path, workers=1, auth="keys", rate_per_s=0.05, rate_burst=5).start()
    try:
        key = create_key(store_of(srv), "r", "jobs:read")
        other = create_key(store_of(srv), "r", "jobs:read")
        with client(srv, key) as c:
            codes = [c.get("/v1/quota").status_code for _ in range(8)]
            assert codes == [200] * 5 + [429] * 3
            r = c.get("/v1/jobs")
            assert r.json()["type"].endswith("rate-limited")
            assert r.headers["ratelimit-policy"] == '"burst";q=5;w=100'
            assert re.fullmatch(r'"burst";r=0;t=\d+', r.headers["ratelimit"])
            assert 1 <= int(r.headers["retry-after"]) <= 100
        with client(srv, other) as c:  # per key
            assert c.get("/v1/quota").status_code == 200
    finally:
        srv.stop()


def test_job_list(keyed: Server) -> None:
    lister = create_key(store_of(keyed), "lister", *ALL)
    with client(keyed, lister) as c:
        ids = []
        for k in range(5):
            labels = {"shot": "010" if k % 2 else "020", "take": str(k)}
            r = c.post("/v1/jobs", json=scene(base_color=[1, 1, 1, k / 10], labels=labels))
            assert r.status_code == 202, r.text
            ids.append(r.json()["id"])
        page = c.get("/v1/jobs", params={"limit": 2}).json()
        seen = [j["id"] for j in page["items"]]
        while page["next_cursor"]:
            page = c.get("/v1/jobs", params={"limit": 2, "cursor": page["next_cursor"]}).json()
            seen += [j["id"] for j in page["items"]]
        assert seen == ids[::-1]  # newest first, each once
        shot = c.get("/v1/jobs", params={"label": "shot:010"}).json()["items"]
        assert [j["id"] for j in shot] == [ids[3], ids[1]]
        assert c.get("/v1/jobs", params={"label": "shot:999"}).json()["items"] == []
        for i in ids:
            wait_terminal(c, i)
        assert len(c.get("/v1/jobs", params={"status": "succeeded"}).json()["items"]) == 5
        assert c.get("/v1/jobs", params={"status": "queued"}).json()["items"] == []
        assert c.get("/v1/jobs", params={"cursor": "nonsense"}).status_code == 422
        far = c.get("/v1/jobs", params={"cursor": "1~zzz"}).json()  # before every job
        assert far == {"items": [], "next_cursor": None}
        assert c.get("/v1/jobs", params={"label": "no-colon"}).status_code == 422


def test_audit(keyed: Server, keys: dict[str, dict[str, Any]]) -> None:
    aud = create_key(store_of(keyed), "aud", *ALL)
    reader = create_key(store_of(keyed), "aud", "jobs:read")
    with client(keyed, aud) as c, client(keyed, reader) as ro:
        job = c.post(
            "/v1/jobs", json=scene(base_color=[0.5, 0.5, 0.5, 1]), headers={"x-request-id": "rid-1"}
        )
        job_id = job.json()["id"]
        c.post(f"/v1/jobs/{job_id}/cancel")
        c.delete(f"/v1/jobs/{job_id}")
        ro.post("/v1/jobs", json=scene())  # 403: recorded too
        c.get("/v1/jobs")  # reads are not audited
        items = c.get("/v1/audit").json()["items"]
        got = [(i["action"], i["status"], i["key_id"]) for i in items]
        assert got == [
            ("job.submit", 403, reader["id"]),
            ("job.delete", 204, aud["id"]),
            ("job.cancel", items[2]["status"], aud["id"]),
            ("job.submit", 202, aud["id"]),
            ("key.create", 201, None),  # texgen keys create: the reader's key, then aud's
            ("key.create", 201, None),
        ]
        assert items[3]["resource"] == f"/v1/jobs/{job_id}" and items[3]["request_id"] == "rid-1"
        assert [i["resource"] for i in items[4:]] == [f"key:{reader['id']}", f"key:{aud['id']}"]
        assert {i["tenant"] for i in items} == {"aud"}
        first = c.get("/v1/audit", params={"limit": 4}).json()
        rest = c.get("/v1/audit", params={"limit": 4, "cursor": first["next_cursor"]}).json()
        assert [i["action"] for i in first["items"] + rest["items"]] == [a for a, _, _ in got]
        assert rest["next_cursor"] is None
        assert c.get("/v1/audit", params={"tenant": "a"}).status_code == 403
    with client(keyed, create_key(store_of(keyed), "aud", "assets:write")) as up:
        r = up.get("/v1/audit")  # reading the audit is reading
        assert r.status_code == 403 and "jobs:read" in r.json()["detail"]
    with client(keyed, keys["admin"]) as admin:
        every = admin.get("/v1/audit", params={"limit": 500}).json()["items"]
        assert {"aud", "ops"} <= {i["tenant"] for i in every}
        made = [i for i in every if i["action"] == "key.create" and i["key_id"] is None]
        assert f"key:{aud['id']}" in {i["resource"] for i in made}  # texgen keys create
        theirs = admin.get("/v1/audit", params={"tenant": "aud"}).json()["items"]
        # the assets:write key's creation (the newest), then what aud's own list showed
        assert [i["action"] for i in theirs] == ["key.create", *[a for a, _, _ in got]]


def test_openapi_declares_bearer(keyed: Server, keys: dict[str, dict[str, Any]]) -> None:
    doc = httpx.get(keyed.url + "/openapi.json").json()
    assert doc["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            if path.startswith("/v1/"):
                # OpenAPI 3.1 lets a bearer requirement list roles: the scope it needs
                (need,) = op["security"]
                assert list(need) == ["bearer"] and len(need["bearer"]) <= 1, (method, path)
                assert set(need["bearer"]) <= set(SCOPES), (method, path)
                assert {"401", "403", "429"} <= set(op["responses"]), (method, path)
            else:
                assert "security" not in op, (method, path)


def test_secrets_stay_secret(keyed: Server, keys: dict[str, dict[str, Any]]) -> None:
    """Not in the log, the metrics, the audit or any stored row (the SQLite file's bytes)."""
    with client(keyed, keys["admin"]) as admin:
        made = admin.post("/v1/keys", json={"tenant": "s", "scopes": ["jobs:read"]}).json()
        with client(keyed, made) as c:
            c.get("/v1/jobs")
            c.post("/v1/jobs", json=scene())  # a 403, audited
        audit = admin.get("/v1/audit", params={"limit": 500}).text
        metrics = admin.get("/metrics").text
    secrets_made = [k["key"].split("_", 2)[2] for k in (*keys.values(), made)]
    db = b"".join(p.read_bytes() for p in keyed.data_dir.glob("jobs.sqlite*"))
    log = keyed.log.read_text()
    assert made["id"] in audit and made["id"].encode() in db  # the ids are there ...
    for secret in secrets_made:  # ... the secrets nowhere
        for where, text in (("log", log), ("metrics", metrics), ("audit", audit)):
            assert secret not in text, where
        assert secret.encode() not in db


def test_every_state_changing_operation_is_audited(keyed: Server) -> None:
    """Each POST, PUT, PATCH and DELETE of the document is an audited action — but the one
    that changes nothing (coordinates computed and returned): a new route cannot be missed."""
    from service.api.audit import ACTIONS

    doc = httpx.get(keyed.url + "/openapi.json").json()
    changing = {
        (method.upper(), path)
        for path, ops in doc["paths"].items()
        for method in ops
        if method in ("post", "put", "patch", "delete")
    }
    assert changing - {("POST", "/v1/texcoords")} == set(ACTIONS)
