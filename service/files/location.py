"""Where results and assets live (DESIGN §20): a local directory or an S3-compatible bucket,
through fsspec (s3fs for ``s3://bucket/prefix``). The endpoint is ``TEXGEN_S3_ENDPOINT_URL``
(unset: AWS), credentials the standard AWS variables (``AWS_ACCESS_KEY_ID``,
``AWS_SECRET_ACCESS_KEY``, ``AWS_REGION`` or ``AWS_DEFAULT_REGION``, or a profile).

Listings are never cached (``use_listings_cache=False``) and every store has its own
filesystem object (``skip_instance_cache``): several processes write the same bucket, and a
cached listing would hide what another wrote. ``check`` is what a worker runs at start: it
makes the bucket when there is none, writes, reads back and deletes one object, and says in
words what is wrong instead of raising."""

from __future__ import annotations

import os
import secrets
import socket
from typing import Any

import fsspec
from fsspec.implementations.local import LocalFileSystem


def filesystem(url: str, endpoint: str | None = None) -> tuple[Any, str]:
    """The fsspec filesystem of ``url`` and the path under it (no trailing slash)."""
    opts: dict[str, Any] = {}
    if url.startswith("s3://"):
        opts = {"skip_instance_cache": True, "use_listings_cache": False}
        client: dict[str, Any] = {}
        region = os.environ.get("AWS_REGION") or os.environ.get("AWS_DEFAULT_REGION")
        if region:  # DESIGN §20 names AWS_REGION; botocore itself reads AWS_DEFAULT_REGION
            client["region_name"] = region
        if endpoint:
            client["endpoint_url"] = endpoint
            opts["config_kwargs"] = {"s3": {"addressing_style": "path"}}
        if client:
            opts["client_kwargs"] = client
    fs, root = fsspec.core.url_to_fs(url, **opts)
    return fs, str(root).rstrip("/")


def is_local(fs: Any) -> bool:
    return isinstance(fs, LocalFileSystem)


def describe(exc: BaseException) -> str:
    """What is wrong with a store, in words a deployment can act on."""
    text = f"{type(exc).__name__}: {exc}"
    low = text.lower()
    if "signature" in low or "accessdenied" in low or "invalidaccesskeyid" in low:
        return f"the store refused the credentials (AWS_ACCESS_KEY_ID / SECRET): {text}"
    if "nosuchbucket" in low or isinstance(exc, FileNotFoundError):
        return f"the bucket does not exist and could not be made: {text}"
    if "connect" in low or "endpoint" in low or isinstance(exc, (OSError, TimeoutError)):
        return f"the store cannot be reached (TEXGEN_S3_ENDPOINT_URL?): {text}"
    return text


class Location:
    """A store's place: its URL, filesystem and root; made once, checked at a worker's start.
    ``ResultStore`` and ``AssetStore`` build on it."""

    def __init__(self, url: str | os.PathLike[str], endpoint: str | None = None) -> None:
        self.url = str(url)
        self.fs, self.root = filesystem(self.url, endpoint)
        self.local = is_local(self.fs)
        if self.local:
            os.makedirs(self.root, exist_ok=True)

    def check(self) -> str | None:
        """What is wrong with the store (None: nothing)."""
        return check(self.fs, self.root)


def check(fs: Any, root: str) -> str | None:
    """None when ``root`` can be written, read and deleted; else what is wrong."""
    probe = f"{root}/.probe-{socket.gethostname()}-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        if not is_local(fs):
            bucket = root.split("/", 1)[0]
            if not fs.exists(bucket):
                fs.mkdir(bucket)
        else:
            fs.makedirs(root, exist_ok=True)
        fs.pipe_file(probe, b"texgen")
        if fs.cat_file(probe) != b"texgen":
            return f"{root}: an object read back differs from what was written"
        fs.rm_file(probe)
    except Exception as exc:  # every failure is a reason, not a crash
        return describe(exc)
    return None
