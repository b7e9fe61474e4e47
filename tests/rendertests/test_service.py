"""``expect`` on the service (DESIGN §25), on both back-ends: a comparison in the job, its
diffs downloadable, a cached render compared on a worker without rendering; and every bad
``expect`` answered 422 at its pointer."""

from __future__ import annotations

import io
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np
import pytest
from PIL import Image
from standardwebhooks import Webhook as Verifier

from renderer.compare import region_mask
from testing.receiver import Receiver
from tests.api.conftest import scene
from tests.api.server import wait_for, wait_terminal
from tests.queue.deploy import Deployment

Deploy = Callable[..., Deployment]


def one_frame(**over: Any) -> dict[str, Any]:
    doc = scene(frames={"times": [0.0]}, **over)
    doc["output"] = {"width": 32, "height": 32, "formats": ["png", "exr"], "texcoords": "none"}
    return doc


def upload(c: httpx.Client, data: bytes) -> str:
    r = c.post("/v1/assets", content=data, headers={"content-type": "image/png"})
    assert r.status_code in (200, 201), r.text
    return str(r.json()["id"])


def png(pixels: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="PNG")
    return out.getvalue()


def painted(frame: np.ndarray) -> tuple[np.ndarray, int]:
    """The frame with a 12×12 square painted where the covered region holds it whole (or
    the largest square that fits), and the square's pixel count."""
    mask = region_mask(frame.astype(np.float32) / 255, "covered")
    for side in (12, 10, 8, 6, 4):
        for y in range(32 - side):
            for x in range(32 - side):
                if mask[y : y + side, x : x + side].all():
                    out = frame.copy()
                    out[y : y + side, x : x + side, :3] = 255 - out[y : y + side, x : x + side, :3]
                    return out, side * side
    raise AssertionError("the cube covers no square")


def submit(c: httpx.Client, doc: dict[str, Any]) -> httpx.Response:
    r = c.post("/v1/jobs", json=doc)
    assert r.status_code in (201, 202), r.text
    return r


def test_a_cached_render_is_compared_on_a_worker(deploy: Deploy) -> None:
    """A reference from the job's own frame passes; a painted square fails with its pixel
    count; each repeat is a cache hit — 202, ``cached_from`` set, nothing rendered — whose
    comparison ran on a worker, with its diff image linked and downloadable; its webhook
    carries the comparison."""
    d = deploy(result_cache=1, webhook_allow_http=1)
    receiver = Receiver("127.0.0.1").start()
    with d.client() as c:
        r = c.post("/v1/webhooks", json={"url": receiver.url, "events": ["job.succeeded"]})
        assert r.status_code == 201, r.text
        secret = r.json()["secret"]
        doc = one_frame()
        first = wait_terminal(c, submit(c, doc).json()["id"])
        assert first["status"] == "succeeded" and first["comparison"] is None
        frame = np.asarray(Image.open(io.BytesIO(c.get(first["links"]["frames"][0]).content)))
        bad, square = painted(frame)
        earlier = [first["id"]]  # the latest succeeded job of the scene is the source
        for reference, verdict, over in ((frame, "pass", 0), (bad, "fail", square)):
            asset = upload(c, png(reference))
            r = submit(c, dict(doc, expect={"references": {"0": {"asset": asset}}}))
            assert r.status_code == 202 and r.json()["cached_from"] == earlier[-1], r.text
            job = wait_terminal(c, r.json()["id"])
            assert job["status"] == "succeeded", job  # a fail is a succeeded job
            assert job["cached_from"] == earlier[-1]
            earlier.append(job["id"])
            assert job["work"]["frames_rendered"] == 0
            comp = job["comparison"]
            assert comp["verdict"] == verdict and comp["metric"] == "abs"
            (f0,) = comp["frames"]
            assert f0["verdict"] == verdict and f0["over_fail"] == over and f0["reference"] == asset
            assert job["links"]["diffs"] == [f0["diff"]] == [f"/v1/jobs/{job['id']}/diff_0000.png"]
            diff = c.get(f0["diff"])
            assert diff.status_code == 200 and diff.headers["content-type"] == "image/png"
            assert (np.asarray(Image.open(io.BytesIO(diff.content))).max() > 0) == (over > 0)
            # the frames are the cached render's
            assert c.get(job["links"]["frames"][0]).content == png_bytes_of(c, first)

            def delivered(job_id: str = job["id"]) -> dict[str, Any] | None:
                for got in receiver.received():
                    event = Verifier(secret).verify(got.body, got.headers)
                    if event["data"]["id"] == job_id:
                        return dict(event["data"])
                return None

            assert wait_for(delivered, 20)["comparison"] == comp  # the webhook carries it
        ready = c.get("/readyz").json()
        assert all(w["renderer_key"] == "llvmpipe" for w in ready["workers"]), ready
    receiver.stop()


def png_bytes_of(c: httpx.Client, job: dict[str, Any]) -> bytes:
    return c.get(job["links"]["frames"][0]).content


def test_a_fresh_render_is_compared(deploy: Deploy) -> None:
    """Without a cache hit the worker renders, then compares: the report says so too."""
    d = deploy()
    with d.client() as c:
        doc = one_frame()
        first = wait_terminal(c, submit(c, doc).json()["id"])
        frame = np.asarray(Image.open(io.BytesIO(png_bytes_of(c, first))))
        asset = upload(c, png(frame))
        doc["expect"] = {"references": {"0": {"asset": asset}}, "metric": "flip"}
        job = wait_terminal(c, submit(c, doc).json()["id"])
        assert job["work"]["frames_rendered"] == 1 and job["cached_from"] is None
        assert job["comparison"]["verdict"] == "pass" and job["comparison"]["metric"] == "flip"
        assert job["comparison"]["frames"][0]["mean"] == 0
        report = c.get(job["links"]["report"]).json()
        assert report["comparison"]["verdict"] == "pass" and report["renderer_key"] == "llvmpipe"


BAD: list[tuple[dict[str, Any], str]] = [
    ({"metric": "mse"}, "/expect/metric"),
    ({"fail": 1.5}, "/expect/fail"),
    ({"fail": 0}, "/expect/fail"),
    ({"fail_percent": 120}, "/expect/fail_percent"),
    ({"warn_percent": -1}, "/expect/warn_percent"),
    ({"fail": 0.01, "warn": 0.02}, "/expect/warn"),
    ({"metric": "psnr", "fail_percent": 1}, "/expect/fail_percent"),
    ({"metric": "psnr", "fail": 300}, "/expect/fail"),
    ({"region": "inside"}, "/expect/region"),
    ({"references": {"1": "@ok"}}, "/expect/references/1"),
    ({"references": {"0": "@small"}}, "/expect/references/0/asset"),
    ({"references": {"0": "@unknown"}}, "/expect/references/0/asset"),
    ({"references": {"0": "@theirs"}}, "/expect/references/0/asset"),
    ({"references": {"0": "@exr-unwritten"}}, "/expect/references/0/asset"),
]


@pytest.fixture(scope="module")
def keyed(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A keys-mode service, a key of tenant ``mine`` and the assets the cases name (one of
    them uploaded by tenant ``theirs``)."""
    d = Deployment(tmp_path_factory.mktemp("keyed"), auth="keys").start()
    scopes = ("jobs:read", "jobs:write", "assets:write")
    mine, theirs = d.key("mine", *scopes), d.key("theirs", *scopes)
    with d.client(mine) as c, d.client(theirs) as other:
        assets = {
            "@ok": upload(c, png(np.zeros((32, 32, 4), np.uint8))),
            "@small": upload(c, png(np.zeros((16, 16, 4), np.uint8))),
            "@unknown": "e" * 64,
            "@theirs": upload(other, png(np.full((32, 32, 4), 9, np.uint8))),
        }
    yield d, mine, assets
    d.stop()


@pytest.mark.parametrize(("bad", "pointer"), BAD)
def test_bad_expect_is_a_422_at_its_pointer(keyed: Any, bad: dict[str, Any], pointer: str) -> None:
    d, mine, assets = keyed
    with d.client(mine) as c:
        doc = one_frame()
        refs = bad.get("references", {"0": "@ok"})
        expect = {**bad, "references": {k: {"asset": assets.get(v, assets["@ok"])}
                                        for k, v in refs.items()}}  # fmt: skip
        if "@exr-unwritten" in refs.values():
            doc["output"]["formats"] = ["exr"]  # a PNG reference, but no PNG frames
        doc["expect"] = expect
        r = c.post("/v1/jobs", json=doc)
        assert r.status_code == 422, r.text
        assert [e["pointer"] for e in r.json()["errors"]] == [pointer], r.json()
        if refs.get("0") in ("@unknown", "@theirs"):  # another tenant's: as no asset at all
            message = f"no asset {assets[refs['0']]}: upload it to /v1/assets first"
            assert r.json()["errors"][0]["message"] == message


def test_the_openapi_document_declares_render_tests(keyed: Any) -> None:
    """The exact contract (DESIGN §11) covers §25: expect in the scene, the comparison and
    its diffs in the job, the diff download, renderer_key in /readyz."""
    d, _, _ = keyed
    with d.client() as c:
        doc = c.get("/openapi.json").json()
    schemas = doc["components"]["schemas"]
    diff = doc["paths"]["/v1/jobs/{job_id}/diff_{n}.png"]["get"]
    assert "image/png" in diff["responses"]["200"]["content"]
    assert {"401", "404", "409"} <= set(diff["responses"])
    assert "ETag" in diff["responses"]["200"]["headers"]
    expect = schemas["Expect"]["properties"]
    assert expect["metric"]["enum"] == ["abs", "flip", "psnr"] and expect["region"]["enum"] == [
        "covered",
        "all",
    ]
    assert expect["references"]["propertyNames"]["pattern"] == "^(0|[1-9][0-9]{0,5})$"
    percent = next(s for s in expect["fail_percent"]["anyOf"] if s.get("type") == "number")
    assert (percent["minimum"], percent["maximum"]) == (0, 100)
    frame = set(schemas["FrameComparison"]["properties"])
    assert frame >= {"frame", "reference", "pixels", "mean", "max", "p99", "over_warn",
                     "over_fail", "share_over_fail", "psnr", "verdict", "diff"}  # fmt: skip
    assert set(schemas["Comparison"]["properties"]) >= {"verdict", "metric", "frames"}
    assert "comparison" in schemas["Job"]["properties"]
    assert "diffs" in schemas["JobLinks"]["properties"]
    assert "renderer_key" in schemas["Worker"]["properties"]
    created = doc["paths"]["/v1/jobs"]["post"]["responses"]
    assert "cached_from" in created["202"]["description"]
