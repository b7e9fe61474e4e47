"""What the client raises: a problem document from the service (RFC 9457) as a
``ProblemError`` — a subclass per status a caller handles — and the client's own errors."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from texgen_client.models import ErrorDetail

if TYPE_CHECKING:
    import httpx

    from texgen_client.models import Job


class TexgenError(Exception):
    """Every error of this package."""


class ProblemError(TexgenError):
    """The service answered with an error: ``status``, ``title``, ``detail`` and ``errors``
    (each a JSON ``pointer`` into the request and a ``message``) of its problem document."""

    def __init__(self, status: int, problem: dict[str, Any], headers: dict[str, str]) -> None:
        self.status = status
        self.problem = problem
        self.headers = headers
        self.type: str = str(problem.get("type") or "about:blank")
        self.title: str = str(problem.get("title") or f"HTTP {status}")
        self.detail: str | None = problem.get("detail")
        self.job_id: str | None = problem.get("job_id")
        self.errors: list[ErrorDetail] = [
            ErrorDetail.from_dict(e) for e in problem.get("errors") or [] if isinstance(e, dict)
        ]
        super().__init__(self.describe())

    def describe(self) -> str:
        lines = [f"HTTP {self.status}: {self.detail or self.title}"]
        lines += [f"  {e.pointer or '/'}: {e.message}" for e in self.errors]
        return "\n".join(lines)


class AuthenticationError(ProblemError):
    """401: no key, or an unknown, revoked or expired one."""


class PermissionDeniedError(ProblemError):
    """403: the key lacks the scope the call needs."""


class NotFoundError(ProblemError):
    """404: no such job, sweep or asset (another tenant's reads the same)."""


class ConflictError(ProblemError):
    """409: e.g. the results of a job that has not succeeded."""


class ValidationError(ProblemError):
    """422: the request (a scene, a sweep) is invalid; ``errors`` name the fields."""


class RateLimitedError(ProblemError):
    """429 that outlasted the client's patience: the rate limit, a full queue or a quota
    (``quota`` names it)."""

    @property
    def quota(self) -> str | None:
        value = self.problem.get("quota")
        return None if value is None else str(value)


BY_STATUS: dict[int, type[ProblemError]] = {
    401: AuthenticationError,
    403: PermissionDeniedError,
    404: NotFoundError,
    409: ConflictError,
    422: ValidationError,
    429: RateLimitedError,
}


def problem_error(response: httpx.Response) -> ProblemError:
    """The exception for an error response (a body that is no problem document still gives
    one, its text as the detail)."""
    try:
        body = response.json()
    except ValueError:
        body = None
    if not isinstance(body, dict):
        body = {"title": response.reason_phrase, "detail": response.text[:500] or None}
    cls = BY_STATUS.get(response.status_code, ProblemError)
    return cls(response.status_code, body, dict(response.headers))


class JobFailedError(TexgenError):
    """A job ended ``failed`` or ``cancelled`` (``job`` is its final state)."""

    def __init__(self, job: Job) -> None:
        self.job = job
        message = f"job {job.id} {job.status}"
        if job.error is not None:
            message += f": {job.error.message}"
            message += "".join(f"\n  {e.pointer or '/'}: {e.message}" for e in job.error.errors)
        super().__init__(message)


class WaitTimeoutError(TexgenError, TimeoutError):
    """``wait`` ran out of time; the job goes on (``job_id``)."""

    def __init__(self, job_id: str, timeout: float) -> None:
        self.job_id = job_id
        super().__init__(f"job {job_id} did not finish within {timeout:g} s")


class WebhookVerificationError(TexgenError):
    """A webhook delivery whose signature or timestamp does not verify."""
