"""Contract: /v1/render, /v1/texcoords, /v1/assets, /healthz, /readyz, /metrics, logs."""

from __future__ import annotations

import base64
import io
import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from prometheus_client.parser import text_string_to_metric_families

from renderer.encode import write_png
from renderer.gl.context import renderer_string
from renderer.render import texcoords_only
from schemas import parse_scene
from tests.api.conftest import scene
from tests.api.server import Server, wait_for, wait_terminal

pytestmark = pytest.mark.gl


def test_render_png_and_exr_by_accept(server: Server) -> None:
    with server.client() as c:
        r = c.post("/v1/render", json=scene())
        assert r.status_code == 200, r.text
        assert r.headers["content-type"] == "image/png"
        assert r.content.startswith(b"\x89PNG")
        job = c.get(r.headers["location"]).json()
        assert job["status"] == "succeeded" and job["progress"]["frames_total"] == 1
        r = c.post("/v1/render", json=scene(), headers={"Accept": "image/x-exr"})
        assert r.headers["content-type"] == "image/x-exr"
        assert r.content.startswith(b"\x76\x2f\x31\x01")
        r = c.post("/v1/render", json=scene(), headers={"Accept": "text/csv"})
        assert r.status_code == 406
        assert r.headers["content-type"] == "application/problem+json"


def test_render_short_wait_is_202_with_the_job(server: Server) -> None:
    """A wait that runs out is not a server error (DESIGN §11): 202, the job, its Location and
    Retry-After; the job goes on. Also for the smallest positive wait a client can send."""
    with server.client() as c:
        for wait in (0.001, 5e-324):
            doc = scene(output={"width": 512, "height": 512, "formats": ["png"]})
            r = c.post("/v1/render", json=doc, params={"wait_s": wait})
            assert r.status_code == 202, r.text
            body = r.json()
            assert body["status"] in ("queued", "running")
            assert r.headers["location"] == f"/v1/jobs/{body['id']}"
            assert int(r.headers["retry-after"]) >= 1
            assert wait_terminal(c, body["id"])["status"] == "succeeded"  # it went on


def occluded(**over: object) -> dict[str, object]:
    """A torus under a projector with a depth pass, baked too, as a turntable of 3 frames."""
    layer = {
        "effect": "projector", "texture": "grid", "eye": [2.2, 0.5, 0.7], "target": [0, 0, 0],
        "fov_y_deg": 40, "combine": "replace",
        "occlusion": {"mode": "depth", "resolution": 96, "filter": "pcf3"},
    }  # fmt: skip
    doc = scene(
        mesh={"builtin": "torus", "subdivisions": 6},
        camera={"eye": [0, 1.0, 3.0], "target": [0, 0, 0], "orbit": {"frames": 3}},
        layers=[layer],
        frames={"times": [0.0]},
        output={"width": 32, "height": 32, "formats": ["png"], "texcoords": "npz",
                "bake": [{"layer": 0, "size": 32, "padding": 2}]},
    )  # fmt: skip
    doc.update(over)
    return doc


def test_render_keeps_a_projectors_depth_map_and_draws_frame_0_only(server: Server) -> None:
    """The worker keeps the depth map between jobs (DESIGN §29): of four /v1/render jobs of
    one scene on two workers, each job drew it or reused it, and at most one a worker drew
    it. The job draws only what the answer carries: one frame of the turntable (frame 0's,
    byte for byte), no bake, no coordinates."""
    with server.client() as c:
        works, frames = [], []
        for _ in range(4):
            r = c.post("/v1/render", json=occluded(), params={"cache": "false"})
            assert r.status_code == 200, r.text
            job = c.get(r.headers["location"]).json()
            works.append(job["work"])
            frames.append(r.content)
            assert job["work"]["frames_rendered"] == 1 and job["progress"]["frames_total"] == 1
            assert job["links"]["bakes"] == [] and job["links"]["texcoords"] is None
        assert [w["depth_passes"] + w["depth_maps_reused"] for w in works] == [1] * 4
        assert sum(w["depth_passes"] for w in works) <= 2
        assert frames == [frames[0]] * 4
        full = c.post("/v1/jobs", json=occluded(), params={"cache": "false"}).json()
        done = wait_terminal(c, full["id"])
        assert done["work"]["frames_rendered"] == 3 and len(done["links"]["bakes"]) == 1
        # the job's frame and its bake share one map (reused within the job)
        assert done["work"]["depth_passes"] + done["work"]["depth_maps_reused"] == 2
        assert c.get(done["links"]["frames"][0]).content == frames[0]


def test_render_invalid_scene_is_422(server: Server) -> None:
    with server.client() as c:
        r = c.post("/v1/render", json=scene(output={"width": 0}))
        assert r.status_code == 422
        assert r.json()["errors"][0]["pointer"] == "/output/width"


def test_texcoords_endpoint_numpy_only(server: Server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    doc = scene()
    with server.client() as c:
        before = c.get("/metrics").text
        r = c.post("/v1/texcoords", json=doc)
        assert r.status_code == 200 and r.headers["content-type"] == "application/x-npz"
        got = np.load(io.BytesIO(r.content))
        texcoords_only(parse_scene(doc), tmp_path / "ref.npz")
        ref = np.load(tmp_path / "ref.npz")
        for k in ref.files:
            np.testing.assert_array_equal(got[k], ref[k])
        r = c.post("/v1/texcoords", json=doc, headers={"Accept": "application/json"})
        assert r.headers["content-type"] == "application/json"
        assert r.json()["layers"][0]["effect"] == "matrix"
        after = c.get("/metrics").text
        # no job was made: the job counts are unchanged
        jobs = [ln for ln in before.splitlines() if ln.startswith("texgen_jobs{")]
        assert jobs == [ln for ln in after.splitlines() if ln.startswith("texgen_jobs{")]


def test_texcoords_export_over_limit_is_422(server: Server) -> None:
    doc = scene(mesh={"builtin": "sphere", "subdivisions": 64}, frames={"count": 1000, "fps": 24})
    with server.client() as c:
        r = c.post("/v1/texcoords", json=doc)
        assert r.status_code == 422, r.text[:300]
        assert r.json()["errors"][0]["pointer"] == "/output/texcoords"


def test_assets_upload_and_use(server: Server) -> None:
    png = _png_bytes()
    with server.client() as c:
        r = c.post("/v1/assets", content=png, headers={"content-type": "image/png"})
        assert r.status_code == 201, r.text
        tex = r.json()
        assert tex["kind"] == "image" and len(tex["id"]) == 64
        assert r.headers["location"] == f"/v1/assets/{tex['id']}"
        again = c.post("/v1/assets", content=png, headers={"content-type": "image/png"})
        assert again.status_code == 200 and again.json()["id"] == tex["id"]
        got = c.get(f"/v1/assets/{tex['id']}")
        assert got.content == png and got.headers["content-type"] == "image/png"
        r = c.post("/v1/assets", files={"file": ("m.obj", _tetra_obj(), "model/obj")})
        assert r.status_code == 201, r.text
        mesh = r.json()
        assert mesh["kind"] == "mesh" and mesh["format"] == "obj"
        doc = scene(
            mesh={"asset": mesh["id"]},
            textures={"img": {"asset": tex["id"]}},
            layers=[{"effect": "matrix", "texture": "img", "source": "position_object"}],
        )
        job = wait_terminal(c, c.post("/v1/jobs", json=doc).json()["id"])
        assert job["status"] == "succeeded", job["error"]
        assert job["work"]["textures_loaded"] == ["img"]
        assert c.get("/v1/assets/" + "f" * 64).status_code == 404


def test_assets_are_blobs_checked_where_a_scene_names_them(server: Server) -> None:
    """Any bytes are stored (content-addressed, answered with the type they came as); a scene
    naming an asset whose bytes do not decode is a 422 at that asset's pointer, before a job
    exists."""
    with server.client() as c:
        r = c.post("/v1/assets", content=b"hello", headers={"content-type": "text/plain"})
        assert r.status_code == 201 and r.json()["kind"] == "other"
        got = c.get(f"/v1/assets/{r.json()['id']}")
        assert got.content == b"hello"
        assert got.headers["content-type"] == "application/octet-stream"
        text_id = r.json()["id"]
        png_id = c.post(  # truncated
            "/v1/assets", content=_png_bytes()[:40], headers={"content-type": "image/png"}
        ).json()["id"]
        empty = c.post(
            "/v1/assets",
            params={"format": "obj"},
            content=b"",
            headers={"content-type": "application/octet-stream"},
        )
        assert empty.status_code == 422  # 0 bytes are no mesh or image (DESIGN §18's "bytes")
        assert empty.json()["errors"] == [{"pointer": "", "message": "0 bytes", "in": "body"}]
        for doc, ptr in (
            (scene(textures={"grid": {"asset": text_id}}), "/textures/grid/asset"),
            (scene(textures={"grid": {"asset": png_id}}), "/textures/grid/asset"),
        ):
            r = c.post("/v1/jobs", json=doc)
            assert r.status_code == 422, r.text
            assert [e["pointer"] for e in r.json()["errors"]] == [ptr]


def test_request_bytes_are_decoded_before_202(server: Server) -> None:
    """Inline image data that is truncated, a header only or empty is the request's fault:
    a 422 naming it, never an accepted job that fails later."""
    png = _png_bytes()
    with server.client() as c:
        for data in (png[: len(png) // 2], png[:33], b""):
            doc = scene(textures={"grid": {"data": base64.b64encode(data).decode()}})
            r = c.post("/v1/jobs", json=doc)
            assert r.status_code == 422, r.text
            assert r.json()["errors"][0]["pointer"] == "/textures/grid/data"
        doc = scene(textures={"grid": {"data": base64.b64encode(png).decode()}})
        assert c.post("/v1/jobs", json=doc).status_code == 202
        huge = {"positions": [[1e308, 0, 0], [0, 1, 0], [1, 0, 0]]}
        r = c.post("/v1/jobs", json=scene(mesh=huge, layers=[], textures={}))
        assert r.status_code == 422
        assert r.json()["errors"][0]["pointer"] == "/mesh/positions/0/0"


def _png_bytes() -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.png"
        y, x = np.mgrid[0:8, 0:8] / 8.0
        img = np.stack([x, y, x * y, np.ones_like(x)], axis=-1).astype(np.float32)
        write_png(path, img, bits=8, compression=6)
        return path.read_bytes()


def _tetra_obj() -> bytes:
    return b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


Samples = dict[tuple[str, tuple[tuple[str, str], ...]], float]


def metric_samples(text: str) -> Samples:
    """Every sample of a Prometheus text exposition, by (name, sorted labels)."""
    return {
        (sample.name, tuple(sorted(sample.labels.items()))): sample.value
        for family in text_string_to_metric_families(text)
        for sample in family.samples
    }


def test_health_ready_metrics(server: Server, gl: Any) -> None:
    """/readyz lists both workers with the GL renderer this machine's EGL gives; /metrics
    parses as Prometheus text, and its counters move with the jobs run here: two more jobs
    succeeded (the store's gauge and the finished counter), two more observations of each
    phase, no worker restart, an empty queue after."""
    with server.client() as c:
        assert c.get("/healthz").json() == {"status": "ok", "auth": "off"}  # a loopback bind
        ready = c.get("/readyz")
        assert ready.status_code == 200
        workers = ready.json()["workers"]
        assert len(workers) == 2
        for w in workers:
            assert w["state"] in ("idle", "busy") and w["pid"]
            assert w["gl_renderer"] == renderer_string(gl)  # the same driver as this process

        def idle() -> Samples | None:
            now = metric_samples(c.get("/metrics").text)
            busy = sum(
                now.get(("texgen_jobs", (("state", s),)), 0.0) for s in ("queued", "running")
            )
            return now if busy == 0 and now[("texgen_queue_depth", ())] == 0 else None

        before = wait_for(idle)  # jobs that earlier tests left going have finished
        ids = [
            c.post("/v1/jobs", json=scene(base_color=[1, 1, 1, a])).json()["id"] for a in (0.3, 0.7)
        ]
        for job_id in ids:
            assert wait_terminal(c, job_id)["status"] == "succeeded"
        finished = ("texgen_jobs_finished_total", (("outcome", "succeeded"),))

        def settled() -> Samples | None:  # the pool counts a job just after it stores it
            m = c.get("/metrics")
            assert m.headers["content-type"].startswith("text/plain")
            now = metric_samples(m.text)
            return now if now.get(finished, 0.0) - before.get(finished, 0.0) >= 2 else None

        after = wait_for(settled)

        def moved(key: tuple[str, tuple[tuple[str, str], ...]]) -> float:
            return after.get(key, 0.0) - before.get(key, 0.0)

        assert moved(finished) == 2
        assert moved(("texgen_jobs", (("state", "succeeded"),))) == 2
        for phase in ("queued", "render", "encode", "total"):
            assert moved(("texgen_job_phase_seconds_count", (("phase", phase),))) == 2, phase
            assert moved(("texgen_job_phase_seconds_sum", (("phase", phase),))) > 0, phase
        assert moved(("texgen_worker_restarts_total", ())) == 0
        assert after[("texgen_queue_depth", ())] == 0
        states = {"idle", "busy"}
        assert sum(after.get(("texgen_workers", (("state", s),)), 0.0) for s in states) == 2
        assert c.get("/openapi.json").json()["paths"]["/v1/jobs"]["post"]["requestBody"]


def test_logs_are_json_lines_with_request_and_job_ids(server: Server) -> None:
    with server.client() as c:
        r = c.post("/v1/jobs", json=scene(), headers={"X-Request-ID": "req-abc"})
        assert r.headers["x-request-id"] == "req-abc"
        job_id = r.json()["id"]
        wait_terminal(c, job_id)
    lines = [json.loads(ln) for ln in server.log.read_text().splitlines() if ln.startswith("{")]
    assert any(ln.get("request_id") == "req-abc" and ln["msg"] == "request" for ln in lines)
    assert any(ln.get("job_id") == job_id and ln["msg"] == "job done" for ln in lines)
