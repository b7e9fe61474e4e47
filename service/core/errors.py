"""The error the application layer raises: a problem (RFC 9457) that the HTTP layer answers
with (``api.problems``). No FastAPI here: workers and the sender raise and catch it too."""

from __future__ import annotations

from schemas import SceneError
from schemas.jobs import ProblemDetail


class ProblemError(Exception):
    """Raised by routes: becomes a problem response."""

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        errors: list[ProblemDetail] | None = None,
        headers: dict[str, str] | None = None,
        job_id: str | None = None,
        type: str = "about:blank",
        quota: str | None = None,
    ) -> None:
        super().__init__(detail)
        self.status, self.detail, self.errors = status, detail, errors
        self.headers, self.job_id = headers or {}, job_id
        self.type, self.quota = type, quota


def invalid(exc: SceneError, what: str = "the scene") -> ProblemError:
    errors = [ProblemDetail(pointer=e.pointer, message=e.message) for e in exc.errors]
    n = len(errors)
    return ProblemError(422, f"{what} has {n} problem{'s' * (n != 1)}", errors=errors)
