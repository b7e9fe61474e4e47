"""Downloads through a ``307`` to a presigned bucket URL (TEXGEN_PRESIGN_S, SeaweedFS on
loopback) with keys on: the client follows it without its key — the bucket refuses a request
that carries one, so a download that arrives proves the key stayed home."""

from __future__ import annotations

from pathlib import Path

import httpx
from texgen_client import Client

from testing.launch import S3Server, Server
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
            leaked = httpx.get(url, headers={"authorization": f"Bearer {key}"})
            assert leaked.status_code >= 400  # the bucket refuses a request with the key
            got = c.download(job, tmp_path / "out")
            assert (tmp_path / "out" / "frame_0000.png").read_bytes() == httpx.get(url).content
            assert len(got.written) == 3
            again = c.download(job, tmp_path / "out")  # If-None-Match is answered before any 307
            assert again.written == [] and len(again.skipped) == 3
    finally:
        srv.stop()
