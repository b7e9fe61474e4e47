"""Contract: /v1/jobs against the real app and its real worker pool."""

from __future__ import annotations

import io
import json

import numpy as np
import OpenImageIO as oiio
import pytest

from renderer.render import texcoords_only
from schemas import parse_scene
from tests.api.conftest import scene, static_scene
from tests.api.server import Server, wait_for, wait_terminal

pytestmark = pytest.mark.gl


def post(client, doc, **headers):  # type: ignore[no-untyped-def]
    return client.post("/v1/jobs", json=doc, headers=headers)


def test_submit_status_results(server: Server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    with server.client() as c:
        r = post(c, scene())
        assert r.status_code == 202
        job = r.json()
        assert r.headers["location"] == f"/v1/jobs/{job['id']}"
        assert job["status"] in ("queued", "running")
        assert job["progress"] == {"frames_done": 0, "frames_total": 2} or job["status"] != "queued"
        done = wait_terminal(c, job["id"])
        assert done["status"] == "succeeded", done
        assert done["attempts"] == 1
        assert done["progress"] == {"frames_done": 2, "frames_total": 2}
        for phase in ("queued", "load", "compile", "upload", "render", "readback", "encode"):
            assert done["timings"][phase] >= 0
        assert done["work"]["frames_rendered"] == 2
        w = done["work"]  # the forward program and, re-shaded, the corner and shading passes
        programs = 1 + (2 if w["frames_reshaded"] else 0)  # (renderer/gl/coherence.py)
        assert w["programs_compiled"] + w["program_cache_hits"] == programs
        assert done["work"]["attributes_uploaded"] == ["position", "uv"]
        assert done["qa"][0]["effect"] == "matrix"
        assert done["started_at"] and done["finished_at"]
        links = done["links"]
        assert len(links["frames"]) == 4
        png = c.get(links["frames"][2])
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
        exr = c.get(f"/v1/jobs/{job['id']}/frames/1.exr")
        assert exr.headers["content-type"] == "image/x-exr"
        for body in (png.content, exr.content):
            path = tmp_path / "f"
            path.write_bytes(body)
            img = oiio.ImageInput.open(str(path))
            assert img is not None
            spec = img.spec()
            assert (spec.width, spec.height, spec.nchannels) == (32, 32, 4)
            img.close()
        npz = c.get(links["texcoords"])
        assert npz.headers["content-type"] == "application/x-npz"
        got = np.load(io.BytesIO(npz.content))
        texcoords_only(parse_scene(scene()), tmp_path / "ref.npz")
        ref = np.load(tmp_path / "ref.npz")
        assert sorted(got.files) == sorted(ref.files)
        for k in ref.files:
            np.testing.assert_array_equal(got[k], ref[k])
        report = c.get(links["report"]).json()
        assert report["gl_renderer"]
        # results of a succeeded job that are not there: a frame past the last is 404; a
        # format the scene did not ask for conflicts with what the job is: 409
        assert c.get(f"/v1/jobs/{job['id']}/frames/2.png").status_code == 404
        r = c.get(f"/v1/jobs/{job['id']}/texcoords.json")
        assert r.status_code == 409 and "output.texcoords" in r.json()["detail"]


def test_texcoords_json_and_exr_only(server: Server) -> None:
    with server.client() as c:
        doc = scene(output={"width": 16, "height": 16, "formats": ["exr"], "texcoords": "json"})
        job = wait_terminal(c, post(c, doc).json()["id"])
        assert job["status"] == "succeeded"
        assert c.get(job["links"]["frames"][0]).status_code == 200
        assert c.get(f"/v1/jobs/{job['id']}/frames/0.png").status_code == 409
        data = c.get(job["links"]["texcoords"]).json()
        assert data["layers"][0]["components"] == ["s", "t"]
        assert len(data["times"]) == 2


def test_unknown_job_is_404_problem(server: Server) -> None:
    with server.client() as c:
        for path in (
            "/v1/jobs/nope",
            "/v1/jobs/nope/events",
            "/v1/jobs/nope/frames/0.png",
            "/v1/jobs/nope/texcoords.npz",
        ):
            r = c.get(path)
            assert r.status_code == 404, path
            assert r.headers["content-type"] == "application/problem+json"
            assert r.json()["status"] == 404
        assert c.delete("/v1/jobs/nope").status_code == 404
        assert c.post("/v1/jobs/nope/cancel").status_code == 404


def test_results_of_unfinished_job_are_409(server: Server) -> None:
    with server.client() as c:
        doc = scene(frames={"count": 12, "fps": 24})
        job = post(c, doc, **{"X-Texgen-Fault": "slow"}).json()
        for path in ("frames/0.png", "texcoords.npz", "report.json"):
            r = c.get(f"/v1/jobs/{job['id']}/{path}")
            assert r.status_code == 409, r.text
            assert "results exist once it has succeeded" in r.json()["detail"]
        c.post(f"/v1/jobs/{job['id']}/cancel")
        assert wait_terminal(c, job["id"])["status"] == "cancelled"


def test_cancel_running_job_stops_within_a_frame(server: Server) -> None:
    with server.client() as c:
        doc = scene(frames={"count": 40, "fps": 24})
        job = post(c, doc, **{"X-Texgen-Fault": "slow"}).json()
        wait_for(lambda: c.get(f"/v1/jobs/{job['id']}").json()["progress"]["frames_done"] >= 2)
        r = c.post(f"/v1/jobs/{job['id']}/cancel")
        assert r.status_code == 202
        at_cancel = r.json()["progress"]["frames_done"]
        final = wait_terminal(c, job["id"], timeout=10)
        assert final["status"] == "cancelled"
        assert final["progress"]["frames_done"] <= at_cancel + 2  # the frame in flight, at most
        assert c.get(f"/v1/jobs/{job['id']}/frames/0.png").status_code == 409
        assert c.post(f"/v1/jobs/{job['id']}/cancel").status_code == 200  # cancelling again: no-op


def test_cancel_finished_job_is_409(server: Server) -> None:
    with server.client() as c:
        job = wait_terminal(c, post(c, scene()).json()["id"])
        r = c.post(f"/v1/jobs/{job['id']}/cancel")
        assert r.status_code == 409
        assert r.json()["detail"] == f"job {job['id']} has already succeeded"


def test_idempotency_key(server: Server) -> None:
    with server.client() as c:
        a = post(c, scene(), **{"Idempotency-Key": "k-1"})
        b = post(c, scene(), **{"Idempotency-Key": "k-1"})
        assert a.status_code == 202 and b.status_code == 200
        assert a.json()["id"] == b.json()["id"]
        assert b.headers["location"] == a.headers["location"]
        other = post(c, scene(base_color=[1, 0, 0, 1]), **{"Idempotency-Key": "k-1"})
        assert other.status_code == 422
        assert "Idempotency-Key" in other.json()["detail"]
        assert post(c, scene()).json()["id"] != a.json()["id"]


def test_events_in_order_and_resumable(server: Server) -> None:
    with server.client() as c:
        job = post(c, scene(frames={"count": 5, "fps": 10})).json()
        events = read_events(c, job["id"])
        names = [e["event"] for e in events]
        assert names[0] == "queued" and names[1] == "running" and names[-1] == "succeeded"
        assert names[2:-1] == ["progress"] * 5
        assert [e["id"] for e in events] == list(range(1, len(events) + 1))
        assert [e["data"]["frames_done"] for e in events[2:-1]] == [1, 2, 3, 4, 5]
        tail = read_events(c, job["id"], last=3)
        assert tail == events[3:]


def read_events(c, job_id: str, last: int | None = None) -> list[dict]:  # type: ignore[no-untyped-def]
    headers = {"Last-Event-ID": str(last)} if last is not None else {}
    out: list[dict] = []
    with c.stream("GET", f"/v1/jobs/{job_id}/events", headers=headers) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        cur: dict = {}
        for line in r.iter_lines():
            if line.startswith("id:"):
                cur["id"] = int(line[3:])
            elif line.startswith("event:"):
                cur["event"] = line[6:].strip()
            elif line.startswith("data:"):
                cur["data"] = json.loads(line[5:])
            elif not line and "event" in cur:
                out.append(cur)
                cur = {}
    return out


def test_bad_input_is_4xx_with_pointer(server: Server) -> None:
    with server.client() as c:
        r = post(c, scene(layers=[{"effect": "projector", "texture": "grid", "near": -1}]))
        assert r.status_code == 422
        assert r.headers["content-type"] == "application/problem+json"
        body = r.json()
        assert any(e["pointer"] == "/layers/0/near" for e in body["errors"]), body
        r = c.post("/v1/jobs", content=b"{not json", headers={"content-type": "application/json"})
        assert r.status_code == 422 and r.json()["errors"][0]["pointer"] == ""
        r = c.post("/v1/jobs", content=b"{}", headers={"content-type": "text/plain"})
        assert r.status_code == 415
        r = c.post(
            "/v1/jobs",
            content=b'{"mesh": {"builtin": "cube"}, "x": NaN}',
            headers={"content-type": "application/json"},
        )
        assert r.status_code == 422
        r = post(c, scene(mesh={"asset": "0" * 64}))
        assert r.status_code == 422 and r.json()["errors"][0]["pointer"] == "/mesh/asset"


def test_body_over_limit_is_413_with_length_or_chunked(server: Server) -> None:
    big = b'{"pad": "' + b"x" * (3 * 1024 * 1024) + b'"}'
    with server.client() as c:
        r = c.post("/v1/jobs", content=big, headers={"content-type": "application/json"})
        assert r.status_code == 413
        assert r.headers["content-type"] == "application/problem+json"

        def chunks():  # type: ignore[no-untyped-def]
            for i in range(0, len(big), 65536):
                yield big[i : i + 65536]

        r = c.post("/v1/jobs", content=chunks(), headers={"content-type": "application/json"})
        assert r.status_code == 413
        assert r.json()["status"] == 413


def test_job_asks_for_its_accuracy_report(server: Server) -> None:
    with server.client() as c:
        doc = scene(report={"accuracy": True, "accuracy_samples": 2})
        job = wait_terminal(c, post(c, doc).json()["id"])
        assert job["status"] == "succeeded", job["error"]
        acc = job["accuracy"]
        assert [f["frame"] for f in acc["frames"]] == [0, 1]
        assert all(0 <= f["rmse"] < 0.2 for f in acc["frames"])
        assert acc["samples_per_pixel"] == 4 and acc["pixels_compared"] == 32 * 32
        assert job["timings"]["accuracy"] > 0
        plain = wait_terminal(c, post(c, scene()).json()["id"])
        assert plain["accuracy"] is None and "accuracy" not in plain["timings"]


def test_mask_when_asked_and_409_when_not(server: Server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """report.mask writes mask.png (linked from the job): alpha = covered, bit 0 of red =
    layer 0 valid, matching the job's QA coverage; a job that did not ask answers 409."""
    projector = {
        "effect": "projector",
        "texture": "grid",
        "eye": [0.4, 0.3, 3],
        "target": [0.4, 0.3, 0],
    }
    doc = scene(frames={"times": [0.0]}, layers=[{**projector, "fov_y_deg": 15}])
    with server.client() as c:
        plain = wait_terminal(c, post(c, doc).json()["id"])
        assert plain["links"]["mask"] is None
        r = c.get(f"/v1/jobs/{plain['id']}/mask.png")
        assert r.status_code == 409 and "report.mask" in r.json()["detail"]
        asked = wait_terminal(c, post(c, {**doc, "report": {"mask": True}}).json()["id"])
        assert asked["status"] == "succeeded", asked
        png = c.get(asked["links"]["mask"])
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    path = tmp_path / "mask.png"
    path.write_bytes(png.content)
    img = oiio.ImageInput.open(str(path))
    assert img is not None
    pixels = img.read_image(format=oiio.UINT8)
    img.close()
    covered = pixels[..., 3] == 255
    assert set(np.unique(pixels[..., 3])) <= {0, 255} and covered.any()
    valid = (pixels[..., 0] & 1).astype(bool)
    assert not (valid & ~covered).any()
    pct = 100.0 * valid.sum() / covered.sum()
    assert 0 < pct < 100
    assert pct == pytest.approx(asked["qa"][0]["coverage_pct"], abs=1e-3)


def test_turntable_animation_is_linked_and_served(server: Server) -> None:
    doc = scene(frames={"times": [0.0]}, camera={"eye": [0, 1, 3], "orbit": {"frames": 3}})
    doc["output"] = {"width": 32, "height": 32, "formats": ["png", "webp"], "texcoords": "none"}
    with server.client() as c:
        job = wait_terminal(c, post(c, doc).json()["id"])
        assert job["status"] == "succeeded", job
        assert job["progress"]["frames_total"] == 3 and job["work"]["frames_rendered"] == 3
        assert len(job["links"]["frames"]) == 3  # the PNG frames; the animation apart
        (webp,) = job["links"]["animations"]
        r = c.get(webp)
        assert r.status_code == 200 and r.headers["content-type"] == "image/webp"
        assert r.content[:4] == b"RIFF" and r.content[8:12] == b"WEBP"
        r = c.get(f"/v1/jobs/{job['id']}/frames.gif")
        assert r.status_code == 409 and "output.formats" in r.json()["detail"]


def test_scene_glb_is_linked_and_served(server: Server) -> None:
    """output.formats glb: scene.glb linked from the job and served as model/gltf-binary (a
    GLB container: magic, version 2, its length); a job that did not ask answers 409."""
    doc = scene(frames={"times": [0.0]})
    doc["output"] = {"width": 32, "height": 32, "formats": ["glb"], "texcoords": "none"}
    with server.client() as c:
        job = wait_terminal(c, post(c, doc).json()["id"])
        assert job["status"] == "succeeded", job
        assert job["links"]["frames"] == [] and job["links"]["animations"] == []
        r = c.get(job["links"]["scene"])
        assert r.status_code == 200 and r.headers["content-type"] == "model/gltf-binary"
        magic, version, length = np.frombuffer(r.content[:12], dtype="<u4")
        assert magic == 0x46546C67 and version == 2 and length == len(r.content)
        plain = wait_terminal(c, post(c, scene(frames={"times": [0.0]})).json()["id"])
        assert plain["links"]["scene"] is None
        r = c.get(f"/v1/jobs/{plain['id']}/scene.glb")
        assert r.status_code == 409 and "output.formats" in r.json()["detail"]


def test_scene_usdz_is_linked_and_served(server: Server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """output.formats usdz: scene.usdz linked from the job, served as model/vnd.usdz+zip with
    its sha256 as ETag (If-None-Match: 304); the bytes open as a stage that validates clean;
    a job that did not ask answers 409."""
    import hashlib

    from pxr import Usd

    from tests.usd.read import validate

    doc = scene(frames={"times": [0.0, 0.5]})
    doc["layers"] = [{"effect": "matrix", "texture": "grid", "scroll_per_s": [0.5, 0.0]}]
    doc["output"] = {"width": 32, "height": 32, "formats": ["usdz"], "texcoords": "none"}
    with server.client() as c:
        job = wait_terminal(c, post(c, doc).json()["id"])
        assert job["status"] == "succeeded", job
        assert job["links"]["frames"] == [] and job["links"]["scene"] is None
        r = c.get(job["links"]["usd"])
        assert r.status_code == 200 and r.headers["content-type"] == "model/vnd.usdz+zip"
        assert r.headers["etag"] == f'"{hashlib.sha256(r.content).hexdigest()}"'
        again = c.get(job["links"]["usd"], headers={"If-None-Match": r.headers["etag"]})
        assert again.status_code == 304
        path = tmp_path / "downloaded.usdz"
        path.write_bytes(r.content)
        stage = Usd.Stage.Open(str(path))
        assert validate(stage) == []
        assert stage.GetTimeCodesPerSecond() == 24 and stage.GetEndTimeCode() == 12
        plain = wait_terminal(c, post(c, scene(frames={"times": [0.0]})).json()["id"])
        assert plain["links"]["usd"] is None
        r = c.get(f"/v1/jobs/{plain['id']}/scene.usdz")
        assert r.status_code == 409 and "usdz" in r.json()["detail"]


def test_environment_job_with_cube_faces_and_a_conversion(server: Server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A cube map from six image textures and one converted from the grid render through the
    service; its export splits into directions and map coordinates as the CLI's does. A cube
    layer on a 2D image, and unequal faces, are 422 naming the field, before any work."""
    faces = {f: f"face_{f}" for f in ("px", "nx", "py", "ny", "pz", "nz")}
    textures: dict[str, object] = {
        f"face_{f}": {"builtin": "checker" if f[0] == "p" else "uv-grid", "size": 16} for f in faces
    }
    textures["sky"] = {"cube_faces": faces}
    textures["grid"] = {"builtin": "uv-grid", "size": 32}
    textures["conv"] = {"convert": "grid", "from": "equirect", "to": "cube", "size": 16}
    layers = [
        {"effect": "environment", "texture": "sky", "mapping": "cube"},
        {"effect": "environment", "texture": "conv", "mapping": "cube", "combine": "add"},
    ]
    doc = scene(textures=textures, layers=layers, frames={"times": [0.0]})
    with server.client() as c:
        job = wait_terminal(c, post(c, doc).json()["id"])
        assert job["status"] == "succeeded", job
        got = np.load(io.BytesIO(c.get(job["links"]["texcoords"]).content))
        texcoords_only(parse_scene(doc), tmp_path / "ref.npz")
        ref = np.load(tmp_path / "ref.npz")
        assert {"layer0", "layer0_map", "layer1_map"} <= set(got.files)
        for k in ref.files:
            np.testing.assert_array_equal(got[k], ref[k])
        bad = scene(textures=textures, layers=[{**layers[0], "texture": "grid"}])
        r = post(c, bad)
        assert r.status_code == 422
        assert [e["pointer"] for e in r.json()["errors"]] == ["/layers/0/texture"]
        uneven = dict(textures)
        uneven["face_nz"] = {"builtin": "checker", "size": 8}
        r = post(c, scene(textures=uneven, layers=layers))
        assert r.status_code == 422
        assert [e["pointer"] for e in r.json()["errors"]] == ["/textures/sky/cube_faces/nz"]


def test_bakes_are_linked_and_served(server: Server) -> None:
    """output.bake: each bake_layer{i}.png|exr linked from the job and served with its
    type; a bake the job was not asked for answers 409."""
    projector = {"effect": "projector", "texture": "grid", "eye": [1, 2, 3], "target": [0, 0, 0]}
    doc = scene(frames={"times": [0.0]})
    doc["layers"] = [*doc["layers"], projector]  # type: ignore[misc]
    doc["output"] = {
        "width": 16, "height": 16, "formats": [], "texcoords": "none",
        "bake": [{"layer": 0, "size": 32}, {"layer": 1, "size": [32, 16], "format": "exr"}],
    }  # fmt: skip
    with server.client() as c:
        job = wait_terminal(c, post(c, doc).json()["id"])
        assert job["status"] == "succeeded", job
        base = f"/v1/jobs/{job['id']}"
        assert job["links"]["bakes"] == [f"{base}/bake_layer0.png", f"{base}/bake_layer1.exr"]
        png = c.get(job["links"]["bakes"][0])
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
        assert png.content[:8] == b"\x89PNG\r\n\x1a\n"
        exr = c.get(job["links"]["bakes"][1])
        assert exr.status_code == 200 and exr.headers["content-type"] == "image/x-exr"
        assert exr.content[:4] == b"\x76\x2f\x31\x01"
        r = c.get(f"{base}/bake_layer1.png")
        assert r.status_code == 409 and "output.bake" in r.json()["detail"]


def test_the_drivers_anisotropic_filter_is_refused_by_default(server: Server) -> None:
    """``software_anisotropy: driver`` restores llvmpipe's unbounded filter (minutes a frame):
    the service takes it only where an operator turned it on (DESIGN §22's 20× bound)."""
    doc = scene(quality={"software_anisotropy": "driver", "anisotropy": 4})
    with server.client() as c:
        r = c.post("/v1/jobs", json=doc)
        assert r.status_code == 422, r.text
        assert [e["pointer"] for e in r.json()["errors"]] == ["/quality/software_anisotropy"]
        assert "TEXGEN_DRIVER_ANISOTROPY" in r.json()["errors"][0]["message"]
        sweep = c.post("/v1/sweeps", json={"scene": doc, "vary": [
            {"pointer": "/base_color", "values": [[1, 1, 1, 1]]}]})  # fmt: skip
        assert sweep.status_code == 422
        assert sweep.json()["errors"][0]["pointer"] == "/scene/quality/software_anisotropy"
        ok = c.post("/v1/jobs", json=scene(quality={"software_anisotropy": "isotropic"}))
        assert ok.status_code in (201, 202), ok.text


def test_a_multi_layer_static_scene_renders_on_the_default_path(server: Server) -> None:
    """DESIGN §24: the two-layer static view that once failed (an animated matrix layer under
    a sphere map) succeeds through the service on the default ``frame_coherence: auto``,
    every frame re-shaded, nothing given up to the forward path."""
    with server.client() as c:
        job = wait_terminal(c, post(c, static_scene()).json()["id"])
        assert job["status"] == "succeeded", job
        assert job["work"]["frames_reshaded"] == 2 and job["work"]["visibility_passes"] == 1
        assert job["work"]["coherence_fallback"] is None
        assert [q["effect"] for q in job["qa"]] == ["matrix", "sphere_map"]
