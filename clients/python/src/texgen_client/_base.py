"""What the sync and the async client share: configuration, request bodies, and how a
response becomes a model or an exception. Neither does any I/O here."""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Union

import httpx

from texgen_client._version import __version__
from texgen_client.errors import problem_error

DEFAULT_URL = "http://127.0.0.1:8000"
Scene = Union[Mapping[str, Any], str, bytes, Path]
Vary = Union[Sequence[Mapping[str, Any]], Mapping[str, Sequence[Any]]]
JOB_ID_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")
MESH_SUFFIXES = ("obj", "glb", "gltf", "ply", "stl", "off")


class Config:
    """A client's settings: the service's URL, the key (sent as Bearer to that origin
    only), time-outs and patience."""

    def __init__(
        self,
        base_url: str | None,
        key: str | None,
        timeout: float,
        patience: float,
        connect_retries: int,
    ) -> None:
        self.base_url = (base_url or os.environ.get("TEXGEN_URL") or DEFAULT_URL).rstrip("/")
        self.key = key if key is not None else os.environ.get("TEXGEN_KEY") or None
        self.timeout = timeout
        self.patience = patience
        self.connect_retries = connect_retries
        self.origin = httpx.URL(self.base_url).copy_with(path="/", query=None, fragment=None)

    def headers(self) -> dict[str, str]:
        out = {"user-agent": f"texgen-client/{__version__}"}
        if self.key:
            out["authorization"] = f"Bearer {self.key}"
        return out

    def same_origin(self, url: httpx.URL) -> bool:
        o = self.origin
        return (url.scheme, url.host, url.port) == (o.scheme, o.host, o.port)


def new_key() -> str:
    """An Idempotency-Key for one call (its retries reuse it)."""
    return uuid.uuid4().hex


def scene_bytes(scene: Scene, labels: Mapping[str, str] | None = None) -> bytes:
    """The request body of a scene given as a mapping, JSON text or bytes, or a file path;
    ``labels`` are added to the scene's own."""
    if isinstance(scene, Path):
        scene = scene.read_bytes()
    if labels is None:
        if isinstance(scene, (str, bytes)):
            return scene.encode() if isinstance(scene, str) else scene
        return json.dumps(scene).encode()
    doc = json.loads(scene) if isinstance(scene, (str, bytes)) else dict(scene)
    doc["labels"] = {**(doc.get("labels") or {}), **labels}
    return json.dumps(doc).encode()


def sweep_body(scene: Scene, vary: Vary) -> bytes:
    """``{"scene": …, "vary": [{"pointer", "values"}, …]}``; ``vary`` as that list or as a
    mapping pointer → values."""
    doc = json.loads(scene_bytes(scene))
    if isinstance(vary, Mapping):
        items: list[dict[str, Any]] = [{"pointer": p, "values": list(v)} for p, v in vary.items()]
    else:
        items = [dict(v) for v in vary]
    return json.dumps({"scene": doc, "vary": items}).encode()


def job_id(job: Any) -> str:
    """The id of a ``Job`` or of an id given as text (checked, so it cannot leave the
    service's path)."""
    value = job if isinstance(job, str) else getattr(job, "id", None)
    if not isinstance(value, str) or not value or not set(value) <= JOB_ID_CHARS:
        raise ValueError(f"not a job id: {job!r}")
    return value


def checked(response: httpx.Response) -> httpx.Response:
    """The response, or its problem as an exception (4xx and 5xx)."""
    if response.status_code >= 400:
        raise problem_error(response)
    return response


def list_params(
    limit: int, status: str | None, label: str | tuple[str, str] | None
) -> dict[str, Any]:
    params: dict[str, Any] = {"limit": limit}
    if status is not None:
        params["status"] = status
    if label is not None:
        params["label"] = label if isinstance(label, str) else f"{label[0]}:{label[1]}"
    return params


def upload_params(path: Path, format: str | None) -> dict[str, str]:
    suffix = path.suffix.lower().lstrip(".")
    fmt = format or (suffix if suffix in MESH_SUFFIXES else None)
    return {"format": fmt} if fmt else {}


def cells(scenes: Iterable[Scene]) -> list[tuple[int, Scene]]:
    return list(enumerate(scenes))
