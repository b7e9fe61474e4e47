"""texgen-client: a Texgen render service from a pipeline — submit, wait, download,
batches under the service's rate limit, and webhook verification. Needs httpx and
standardwebhooks, nothing of the renderer."""

from __future__ import annotations

from texgen_client._version import __version__
from texgen_client.aio import AsyncClient
from texgen_client.client import Client
from texgen_client.errors import (
    AuthenticationError,
    ConflictError,
    JobFailedError,
    NotFoundError,
    PermissionDeniedError,
    ProblemError,
    RateLimitedError,
    TexgenError,
    ValidationError,
    WaitTimeoutError,
    WebhookVerificationError,
)
from texgen_client.models import (
    Asset,
    BatchResult,
    Comparison,
    Download,
    ErrorDetail,
    Event,
    FrameComparison,
    Job,
    JobError,
    JobLinks,
    JobPage,
    Progress,
    Sweep,
    SweepCell,
)
from texgen_client.webhooks import verify_webhook

__all__ = [
    "Asset",
    "AsyncClient",
    "AuthenticationError",
    "BatchResult",
    "Client",
    "Comparison",
    "ConflictError",
    "Download",
    "ErrorDetail",
    "Event",
    "FrameComparison",
    "Job",
    "JobError",
    "JobFailedError",
    "JobLinks",
    "JobPage",
    "NotFoundError",
    "PermissionDeniedError",
    "ProblemError",
    "Progress",
    "RateLimitedError",
    "Sweep",
    "SweepCell",
    "TexgenError",
    "ValidationError",
    "WaitTimeoutError",
    "WebhookVerificationError",
    "__version__",
    "verify_webhook",
]
