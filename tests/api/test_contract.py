"""The contract's details (DESIGN §11): ETags and 304s, SSE resumed past the end, 405 with
every allowed method, offline API docs, and a generated client that keeps binary results."""

from __future__ import annotations

import io
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np

from tests.api.conftest import scene
from tests.api.server import Server, wait_terminal


def test_downloads_carry_etag_and_answer_304(server: Server) -> None:
    with server.client() as c:
        job = wait_terminal(c, c.post("/v1/jobs", json=scene()).json()["id"])
        for path in ("frames/0.png", "frames/1.exr", "texcoords.npz", "report.json"):
            url = f"/v1/jobs/{job['id']}/{path}"
            r = c.get(url)
            assert r.status_code == 200
            etag = r.headers["etag"]
            import hashlib

            assert etag == f'"{hashlib.sha256(r.content).hexdigest()}"', path
            assert r.headers["cache-control"] == "public, max-age=31536000, immutable"
            again = c.get(url, headers={"If-None-Match": etag})
            assert again.status_code == 304 and again.content == b""
            assert again.headers["etag"] == etag
            assert c.get(url, headers={"If-None-Match": f'W/{etag}, "x"'}).status_code == 304
            assert c.get(url, headers={"If-None-Match": '"other"'}).status_code == 200
        octet = c.get(
            f"/v1/jobs/{job['id']}/frames/0.png", headers={"Accept": "application/octet-stream"}
        )
        assert octet.headers["content-type"] == "application/octet-stream"
        assert octet.content.startswith(b"\x89PNG")


def test_events_resumed_at_or_past_the_end_close_at_once(server: Server) -> None:
    with server.client() as c:
        job_id = c.post("/v1/jobs", json=scene()).json()["id"]
        wait_terminal(c, job_id)
        full = c.get(f"/v1/jobs/{job_id}/events").text
        last = max(int(line[4:]) for line in full.splitlines() if line.startswith("id: "))
        for resume in (last, last + 5):
            t0 = time.monotonic()
            r = c.get(f"/v1/jobs/{job_id}/events", headers={"Last-Event-ID": str(resume)})
            assert r.status_code == 200
            assert time.monotonic() - t0 < 2.0  # no pings forever: closed at once
            assert "event:" not in r.text
        tail = c.get(f"/v1/jobs/{job_id}/events", headers={"Last-Event-ID": str(last - 1)}).text
        assert tail.count("event: ") == 1 and "event: succeeded" in tail


def test_405_lists_every_allowed_method(server: Server) -> None:
    with server.client() as c:
        r = c.request("OPTIONS", "/v1/jobs/abc")
        assert r.status_code == 405
        assert r.headers["allow"] == "DELETE, GET"
        assert r.headers["content-type"] == "application/problem+json"
        assert c.put("/v1/jobs").headers["allow"] == "GET, POST"  # submit, and the list


def test_docs_are_served_offline(server: Server) -> None:
    with server.client() as c:
        for page in ("/docs", "/redoc"):
            html = c.get(page).text
            assert "https://" not in html and "http://" not in html, page
            for ref in ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js"):
                if ref in html:
                    asset = c.get(f"/static/docs/{ref}")
                    assert asset.status_code == 200 and len(asset.content) > 10_000


def test_generated_client_submits_and_downloads(server: Server, tmp_path: Path) -> None:
    """openapi-python-client builds a client from the live document; it submits a job and
    keeps the frame, the npz and the typed JSON coordinates."""
    spec = tmp_path / "openapi.json"
    spec.write_bytes(httpx.get(f"{server.url}/openapi.json").content)
    gen = Path(sys.executable).with_name("openapi-python-client")
    out = subprocess.run(
        [str(gen), "generate", "--path", str(spec), "--meta", "none", "--output-path", "tg"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Unsupported content_type" not in out.stdout + out.stderr
    code = f"""
import io, sys, time
import numpy as np
from tg import Client
from tg.api.jobs import create_job, get_job, frame_png, texcoords_npz
from tg.api.render import texcoords_v1_texcoords_post as texcoords
from tg.models import Scene
client = Client(base_url={server.url!r}, timeout=60)
doc = {scene(output={"width": 32, "height": 32, "formats": ["png"], "texcoords": "npz"})!r}
job = create_job.sync(client=client, body=Scene.from_dict(doc), cache=False)
while get_job.sync(client=client, job_id=job.id).status.value != "succeeded":
    time.sleep(0.05)
png = frame_png.sync_detailed(client=client, job_id=job.id, n=0)
assert png.status_code == 200 and png.parsed.payload.read().startswith(b"\\x89PNG"), png
npz = texcoords_npz.sync_detailed(client=client, job_id=job.id)
arrays = np.load(io.BytesIO(npz.parsed.payload.read()))
assert arrays["layer0"].shape[0] == 2
coords = texcoords.sync_detailed(client=client, body=Scene.from_dict(doc))
assert coords.status_code == 200 and np.load(io.BytesIO(coords.content))["layer0"].shape[0] == 2
print("ok", job.id)
"""
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0 and run.stdout.startswith("ok"), run.stdout + run.stderr
    typed = httpx.get(f"{server.url}/v1/jobs/{run.stdout.split()[1]}/texcoords.npz").content
    assert np.load(io.BytesIO(typed))["layer0"].shape[0] == 2


def test_every_reference_in_the_document_resolves(server: Server) -> None:
    """Every ``$ref`` of /openapi.json names a schema the document holds (a route whose body
    schema is written by hand names its model: it must be registered, or clients and
    schemathesis skip the body)."""
    doc = httpx.get(f"{server.url}/openapi.json").json()
    refs: set[str] = set()

    def walk(node: object) -> None:
        if isinstance(node, dict):
            if isinstance(node.get("$ref"), str):
                refs.add(node["$ref"])
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(doc)
    schemas = doc["components"]["schemas"]
    missing = sorted(r for r in refs if r.removeprefix("#/components/schemas/") not in schemas)
    assert refs and missing == []
    assert "#/components/schemas/SweepRequest" in refs
