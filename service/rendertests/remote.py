"""A case run on a service (``texgen test --service URL --key K``): the service renders and
compares (DESIGN §25), this side uploads and downloads. ``Service`` is the narrow interface
the runner needs — upload a file → asset id, submit a scene → job, wait, fetch a file —
over httpx; ``texgen_client.Client`` (DESIGN §27) offers the same and can replace it."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Any

import httpx

from schemas.expect import FrameComparison
from service.rendertests.suite import Case, Outcome, failed_to_render, figures, replace_files

TERMINAL = ("succeeded", "failed", "cancelled")
MEDIA = {".png": "image/png", ".exr": "image/x-exr", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


class ServiceError(Exception):
    """The service refused a request: its problem document's fields, in one line."""

    def __init__(self, status: int, problem: dict[str, Any]) -> None:
        errors = problem.get("errors") or []
        where = "; ".join(f"{e.get('pointer')}: {e.get('message')}" for e in errors)
        super().__init__(f"{status} {problem.get('title', '')}" + (f" ({where})" if where else ""))
        self.status = status


class Service:
    def __init__(self, url: str, key: str | None = None, timeout_s: float = 600.0) -> None:
        headers = {"Authorization": f"Bearer {key}"} if key else {}
        self.http = httpx.Client(base_url=url, headers=headers, timeout=60.0)
        self.timeout_s = timeout_s
        self.uploaded: dict[str, str] = {}

    def close(self) -> None:
        self.http.close()

    def _ok(self, r: httpx.Response) -> dict[str, Any]:
        if r.status_code >= 400:
            try:
                problem = r.json()
            except ValueError:
                problem = {"title": r.text[:200]}
            raise ServiceError(r.status_code, problem)
        body: dict[str, Any] = r.json()
        return body

    def renderer_key(self) -> str | None:
        """The first ready worker's renderer key (``/readyz``)."""
        for w in self.http.get("/readyz").json().get("workers", []):
            if w.get("renderer_key"):
                return str(w["renderer_key"])
        return None

    def upload(self, path: Path, fmt: str | None = None) -> str:
        """The file as the tenant's asset (uploaded once per run); its id."""
        data = path.read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        if digest not in self.uploaded:
            media = "application/octet-stream" if fmt else MEDIA.get(path.suffix.lower())
            params = {"format": fmt} if fmt else {}
            r = self.http.post(
                "/v1/assets", content=data, params=params,
                headers={"content-type": media or "application/octet-stream"},
            )  # fmt: skip
            self.uploaded[digest] = str(self._ok(r)["id"])
        return self.uploaded[digest]

    def submit(self, scene: dict[str, Any]) -> dict[str, Any]:
        return self._ok(self.http.post("/v1/jobs", json=scene))

    def wait(self, job: dict[str, Any]) -> dict[str, Any]:
        deadline = time.monotonic() + self.timeout_s
        while job["status"] not in TERMINAL:
            if time.monotonic() > deadline:
                raise TimeoutError(f"job {job['id']} is still {job['status']}")
            time.sleep(0.2)
            job = self._ok(self.http.get(f"/v1/jobs/{job['id']}"))
        return job

    def fetch(self, url: str, path: Path) -> Path:
        r = self.http.get(url)
        if r.status_code >= 400:
            raise ServiceError(r.status_code, {"title": f"GET {url}"})
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(r.content)
        return path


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
    """Submit the case, wait, download its frames and diffs into ``work/<case>/``."""
    job = service.wait(service.submit(_scene(case, service)))
    if job["status"] != "succeeded":
        why = (job.get("error") or {}).get("message") or job["status"]
        return failed_to_render(case, f"job {job['id']} {job['status']}: {why}")
    out = work / case.name
    compared = {f["frame"]: f for f in (job.get("comparison") or {}).get("frames", [])}
    metric = (job.get("comparison") or {}).get("metric", "abs")
    outcomes = []
    for k in range(case.frames):
        ref = case.found.get(k)
        kind = ref.suffix.lstrip(".") if ref is not None else "png"
        new = service.fetch(
            f"/v1/jobs/{job['id']}/frames/{k}.{kind}", out / f"frame_{k:04d}.{kind}"
        )
        if ref is None or k not in compared:
            outcomes.append(Outcome(case.name, k, "fail", "no reference", new=new))
            continue
        c = FrameComparison.model_validate(compared[k])
        diff = service.fetch(str(c.diff), out / f"diff_{k:04d}.png")
        outcomes.append(Outcome(case.name, k, c.verdict, figures(c, metric), c, new, ref, diff))
    return outcomes
