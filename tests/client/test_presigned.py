"""What the client sends where on a download's redirect: to another origin (a presigned
bucket URL; here a loopback receiver on ::1) no key, to the service's own origin the key.
The real 307 from SeaweedFS is followed in tests/queue/test_object_store.py
(``test_presigned_downloads``: ``texgen submit``, which is this client)."""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

from texgen_client import Client, Job

from testing.receiver import Receiver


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
