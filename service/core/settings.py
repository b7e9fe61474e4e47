"""Service settings (``TEXGEN_*`` environment variables), read once per app."""

from __future__ import annotations

import ipaddress
import os
from pathlib import Path
from typing import Literal

from pydantic import Field, computed_field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from schemas import Limits
from service.core.ssrf import IPNetwork, networks


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or a name) binds loopback only: a public bind must never
    start without keys by accident. ``localhost`` counts; ``0.0.0.0``, ``::`` and names do
    not."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def default_workers() -> int:
    return max(1, min(4, os.cpu_count() or 1))


class Settings(BaseSettings):
    """Everything ``texgen serve`` can be told; limits come from ``TEXGEN_LIMIT_*``."""

    model_config = SettingsConfigDict(env_prefix="TEXGEN_", frozen=True)

    data_dir: Path = Field(Path("texgen-data"), description="job table, results and assets")
    workers: int = Field(default_factory=default_workers, ge=1, le=64)
    queue_capacity: int = Field(256, ge=1, description="queued jobs before 429")
    time_limit_s: float = Field(300.0, gt=0, description="one attempt of one job")
    max_attempts: int = Field(3, ge=1, description="attempts before a crashing job fails")
    retention_s: float = Field(24 * 3600.0, gt=0, description="how long results are kept")
    cleanup_interval_s: float = Field(60.0, gt=0)
    render_wait_s: float = Field(60.0, gt=0, description="POST /v1/render waits this long")
    drain_grace_s: float = Field(10.0, ge=0, description="running jobs get this on SIGTERM")
    cancel_grace_s: float = Field(5.0, gt=0, description="then a cancelled worker is killed")
    worker_start_s: float = Field(60.0, gt=0, description="EGL start-up allowance")
    png_compression: int = Field(
        1,
        ge=0,
        le=9,
        description="PNG frames: 1 = fpng for 8-bit (fastest, exact pixels), else zlib level",
    )
    encode_threads: int | None = Field(
        None, ge=1, description="PNG/EXR encoding threads per worker; default cores / workers"
    )
    gl_threads: int | None = Field(
        None, ge=1, description="llvmpipe threads per worker; default cores / workers"
    )
    driver_anisotropy: bool = Field(
        False,
        description="take scenes asking quality.software_anisotropy: driver (unbounded on a"
        " software rasteriser: a 48² frame took minutes on llvmpipe; fine on GPUs)",
    )
    fault_injection: bool = Field(False, description="honour X-Texgen-Fault (tests only)")
    result_cache: bool = Field(
        True,
        description="answer a scene identical to a succeeded job's from that job's files"
        " (DESIGN §11); false renders every job",
    )
    broker: str | None = Field(
        None, description="redis://…: the distributed back-end (Celery); unset: embedded"
    )
    result_store: str | None = Field(
        None,
        description="results: a directory or s3://bucket/prefix (DESIGN §20), the same for"
        " the API and every worker; default data_dir/results",
    )
    asset_store: str | None = Field(
        None, description="assets: a directory or s3://bucket/prefix; default data_dir/assets"
    )
    asset_dir: Path | None = Field(None, description="assets: a directory (asset_store's old name)")
    s3_endpoint_url: str | None = Field(
        None, description="the S3 API's endpoint (SeaweedFS, MinIO…); unset: AWS"
    )
    presign_s: int | None = Field(
        None,
        ge=1,
        le=7 * 86400,
        description="downloads from a bucket answer 307 to a URL presigned for this long",
    )
    visibility_timeout_s: float | None = Field(
        None, gt=0, description="broker redelivery of an unacked job; default time limit + 60"
    )
    lease_s: float = Field(
        30.0, gt=0, description="a running job without a heartbeat for this long is re-queued"
    )
    limits: Limits = Field(default_factory=Limits)
    host: str = Field("127.0.0.1", description="the address the API binds (decides `auth`)")
    auth: Literal["off", "keys"] | None = Field(
        None,
        description="off: every request is tenant 'local'; keys: Bearer API keys (DESIGN §18)."
        " Default: off on a loopback bind, keys otherwise",
    )
    rate_per_s: float = Field(20.0, gt=0, description="requests per second per key")
    rate_burst: int = Field(40, ge=1, description="requests a key may make at once")
    gl_max_texture_size: int = Field(
        16384,
        ge=1,
        description="the workers' GL_MAX_TEXTURE_SIZE until they report theirs"
        " (Celery workers do not: llvmpipe's by default)",
    )
    gl_max_renderbuffer_size: int = Field(
        16384, ge=1, description="the workers' GL_MAX_RENDERBUFFER_SIZE until they report"
    )
    gl_max_samples: int = Field(
        4, ge=0, description="the workers' GL_MAX_SAMPLES until they report"
    )
    gl_max_attachment_mb: int = Field(
        2048,
        ge=1,
        description="one framebuffer attachment's size at most (llvmpipe's: 2 GiB; no GL"
        " query says so)",
    )
    gl_memory_budget_mb: int = Field(
        8192,
        ge=1,
        description="a scene's estimated worker memory at most where worker_memory_mb is unset"
        " (refused at submit with a 422; the rule: service/jobs/fit.py)",
    )
    worker_memory_mb: int | None = Field(
        None,
        ge=1,
        description="a GL worker's resident memory at most (VmRSS, not address space): a job"
        " that passes it fails with kind memory, not retried, the worker replaced; unset: none",
    )
    disk_reserve_mb: int = Field(
        16,
        ge=0,
        description="space held on the data directory's file system for the job store's"
        " commits when the disk is full (deletes free space; DESIGN §28); 0: none",
    )
    disk_min_free_mb: int = Field(
        64,
        ge=0,
        description="below this much free space, submits and uploads answer 507 and no job"
        " starts; GET and DELETE go on",
    )
    quota_running_jobs: int | None = Field(None, ge=0, description="per tenant; unset: none")
    quota_queued_jobs: int | None = Field(None, ge=0, description="per tenant; unset: none")
    quota_work_pixels_24h: int | None = Field(
        None, ge=0, description="rendered pixels (DESIGN §9's measure) per rolling 24 h"
    )
    quota_stored_bytes: int | None = Field(
        None, ge=0, description="result and asset bytes per tenant; unset: none"
    )
    webhook_timeout_s: float = Field(
        15.0, gt=0, le=300, description="one delivery attempt, connect to last byte"
    )
    webhook_retry_s: str = Field(
        "5,300,1800,7200,18000,36000,36000",
        description="seconds before each retry of a failed delivery (±20 % jitter);"
        " then it has failed",
    )
    webhook_allow_http: bool = Field(False, description="let endpoints be http:// (tests)")
    webhook_allow_cidrs: str = Field(
        "",
        description="comma-separated ranges receivers may be in although the SSRF guard"
        " refuses them (a private deployment, tests: 127.0.0.0/8,::1/128)",
    )
    webhook_egress: Literal["public", "allowed"] = Field(
        "public",
        description="public: receivers at any public address (the SSRF guard); allowed: only"
        " in webhook_allow_cidrs, hosts written as addresses, no name resolved (a private"
        " deployment with known receivers; the tests)",
    )
    webhook_concurrency: int = Field(16, ge=1, le=256, description="attempts at once per API")

    @field_validator("webhook_retry_s")
    @classmethod
    def _delays(cls, value: str) -> str:
        try:
            delays = [float(p) for p in value.split(",")]
        except ValueError:
            raise ValueError("a comma-separated list of seconds") from None
        if not delays or any(not (0 < d <= 7 * 86400) for d in delays):
            raise ValueError("each delay more than 0 and at most 7 days")
        return value

    @field_validator("webhook_allow_cidrs")
    @classmethod
    def _cidrs(cls, value: str) -> str:
        networks(value)
        return value

    def retry_delays(self) -> list[float]:
        return [float(p) for p in self.webhook_retry_s.split(",")]

    def allow_networks(self) -> list[IPNetwork]:
        return networks(self.webhook_allow_cidrs)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def auth_mode(self) -> Literal["off", "keys"]:
        """``auth``, or its default: ``off`` only where the API binds a loopback address."""
        if self.auth is not None:
            return self.auth
        return "off" if is_loopback(self.host) else "keys"

    @computed_field  # type: ignore[prop-decorator]
    @property
    def results_location(self) -> str:
        """Where results go: ``result_store``, or ``data_dir/results``."""
        return self.result_store or str(self.data_dir / "results")

    @computed_field  # type: ignore[prop-decorator]
    @property
    def assets_location(self) -> str:
        """Where assets go: ``asset_store``, ``asset_dir``, or ``data_dir/assets``."""
        return self.asset_store or str(self.asset_dir or self.data_dir / "assets")

    @computed_field  # type: ignore[prop-decorator]
    @property
    def scratch_dir(self) -> Path:
        """Attempts render here, then publish to the result store."""
        return self.data_dir / "tmp"

    @computed_field  # type: ignore[prop-decorator]
    @property
    def jobs_db(self) -> Path:
        """The embedded back-end's job table."""
        return self.data_dir / "jobs.sqlite"

    def stale_s(self) -> float:
        """An attempt's prefix without a manifest older than this is dead (no attempt runs
        longer than its hard time limit); the cleaner removes it."""
        return self.time_limit_s + 600.0

    def visibility(self) -> float:
        return self.visibility_timeout_s or self.time_limit_s + 60.0

    def share(self, per_machine: int | None = None) -> int:
        """One worker's share of the cores when ``per_machine`` (default: ``workers``) run
        here: llvmpipe and the encoders must not fight."""
        return max(1, (os.cpu_count() or 1) // (per_machine or self.workers))

    def threads_per_worker(self, per_machine: int | None = None) -> int:
        return self.gl_threads or self.share(per_machine)

    def encoders_per_worker(self, per_machine: int | None = None) -> int:
        return self.encode_threads or self.share(per_machine)
