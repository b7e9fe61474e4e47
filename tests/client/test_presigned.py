"""Downloads through a ``307`` to a presigned bucket URL: the real thing (TEXGEN_PRESIGN_S,
SeaweedFS on loopback, keys on), and what the client sends where — a redirect to another
origin (a loopback receiver on ::1) carries no key, one to the service's own origin does."""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import httpx
from texgen_client import Client, Job

from testing.launch import S3Server, Server
from testing.receiver import Receiver
from tests.client.conftest import tiny
from tests.keys import ALL, create_key
from tests.queue.test_object_store import bucket_settings, s3  # noqa: F401 (the fixture)


def test_download_follows_a_presigned_redirect_without_the_key(
    tmp_path: Path,
    s3: S3Server,  # noqa: F811
) -> None:
    settings = bucket_settings(s3)
    srv = Server(tmp_path / "api", workers=1, presign_s=60, auth="keys", **settings).start()
    try:
        key = create_key(["--data-dir", str(srv.data_dir)], "presign", *ALL)["key"]
        with Client(srv.url, key) as c:
            job = c.wait(c.submit(tiny(1)), timeout=120)
            frame = job.links.frames[0]
            r = c._http.get(frame)
            assert r.status_code == 307  # the service does redirect
            url = r.headers["location"]
            got = c.download(job, tmp_path / "out")
            assert (tmp_path / "out" / "frame_0000.png").read_bytes() == httpx.get(url).content
            assert len(got.written) == 3
            again = c.download(job, tmp_path / "out")  # If-None-Match is answered before any 307
            assert again.written == [] and len(again.skipped) == 3
    finally:
        srv.stop()


def origin(bucket: str) -> tuple[ThreadingHTTPServer, list[dict[str, str]]]:
    """A loopback stand-in for the service's download routes: ``/v1/jobs/j/frames/0.png``
    answers 307 to ``bucket``, ``/v1/jobs/j/report.json`` 307 to its own ``/moved``; every
    request's headers are kept."""
    seen: list[dict[str, str]] = []

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            seen.append({"path": self.path, **{k.lower(): v for k, v in self.headers.items()}})
            if self.path.endswith("/0.png"):
                self.send_response(307)
                self.send_header("Location", bucket)
            elif self.path.endswith("report.json"):
                self.send_response(307)
                self.send_header("Location", "/moved")
            else:
                self.send_response(200)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def log_message(self, *args: Any) -> None:
            pass

    srv = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv, seen


def test_the_key_never_goes_to_another_origin(tmp_path: Path) -> None:
    bucket = Receiver("::1").start()
    srv, seen = origin(bucket.url.replace("/hook", "/bucket/0.png?X-Amz-Signature=s"))
    base = f"http://127.0.0.1:{srv.server_address[1]}"
    links = {"self": "/v1/jobs/j", "events": "/v1/jobs/j/events",
             "frames": ["/v1/jobs/j/frames/0.png"], "report": "/v1/jobs/j/report.json"}  # fmt: skip
    progress = {"frames_done": 1, "frames_total": 1}
    job = Job.from_dict(
        {"id": "j", "status": "succeeded", "attempts": 1, "created_at": "now",
         "progress": progress, "links": links}
    )  # fmt: skip
    try:
        with Client(base, "tg_id_secret") as c:
            got = c.download(job, tmp_path)
        assert sorted(p.name for p in got.written) == ["frame_0000.png", "report.json"]
        (at_bucket,) = bucket.received("/bucket/0.png?X-Amz-Signature=s")
        assert not any(k.lower() == "authorization" for k in at_bucket.headers)
        moved = next(h for h in seen if h["path"] == "/moved")
        assert moved["authorization"] == "Bearer tg_id_secret"  # its own origin: the key goes
    finally:
        srv.shutdown()
        srv.server_close()
        bucket.stop()
