"""A case run on a service (``texgen test --service URL --key K``): the service renders and
compares (DESIGN §25); this side uploads the case's files and references and downloads its
frames and diffs — through the client library (``texgen_client``, DESIGN §27), so a suite
gets its patience (429 / 503 waited out, idempotent retries), its sha256-first uploads (a
reference the tenant has is not sent again) and its ETag-checked downloads."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from texgen_client import Client, ProblemError

from schemas.expect import FrameComparison
from service.rendertests.suite import Case, Outcome, failed_to_render, figures, replace_files

__all__ = ["ProblemError", "Service", "run_case"]


class Service:
    """The client, and how long a case may take."""

    def __init__(self, url: str, key: str | None = None, timeout_s: float = 600.0) -> None:
        self.client = Client(url, key=key)
        self.timeout_s = timeout_s

    def close(self) -> None:
        self.client.close()

    def renderer_key(self) -> str | None:
        """The first worker's renderer key (``/readyz``)."""
        for w in self.client.ready().get("workers", []):
            if w.get("renderer_key"):
                return str(w["renderer_key"])
        return None

    def upload(self, path: Path, fmt: str | None = None) -> str:
        return self.client.upload(path, format=fmt)


def _scene(case: Case, service: Service) -> dict[str, Any]:
    """The case's scene, its files uploaded, its references in ``expect``."""
    scene: dict[str, Any] = replace_files(
        case.scene, case.path.parent, lambda p, fmt: {"asset": service.upload(p, fmt)}
    )
    refs = {str(k): {"asset": service.upload(p)} for k, p in sorted(case.found.items())}
    if refs:
        scene["expect"] = {**case.tolerances, "references": refs}
    return scene


def run_case(case: Case, service: Service, work: Path) -> list[Outcome]:
    """Submit the case, wait, download its outputs (frames, diffs) into ``work/<case>/``."""
    client = service.client
    job = client.wait(client.submit(_scene(case, service)), timeout=service.timeout_s)
    if job.status != "succeeded":
        why = job.error.message if job.error else job.status
        return failed_to_render(case, f"job {job.id} {job.status}: {why}")
    out = work / case.name
    client.download(job, out)
    comparison = job.raw.get("comparison") or {}
    compared = {f["frame"]: f for f in comparison.get("frames", [])}
    metric = comparison.get("metric", "abs")
    outcomes = []
    for k in range(case.frames):
        ref = case.found.get(k)
        new = out / f"frame_{k:04d}.{ref.suffix.lstrip('.') if ref is not None else 'png'}"
        if ref is None or k not in compared:
            outcomes.append(Outcome(case.name, k, "fail", "no reference", new=new))
            continue
        c = FrameComparison.model_validate(compared[k])
        diff = out / f"diff_{k:04d}.png"
        outcomes.append(Outcome(case.name, k, c.verdict, figures(c, metric), c, new, ref, diff))
    return outcomes
