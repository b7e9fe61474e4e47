"""What the embedded pool and its worker processes say to each other over their pipe: small
frozen dataclasses (pickled), one per message. The worker gets the ``Settings`` themselves at
spawn, and a ``WorkerStart`` with what only the parent knows."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class WorkerStart:
    parent_pid: int  # the worker exits when this process dies
    log_level: str


# -- pool → worker


@dataclass(frozen=True)
class RunJob:
    id: str
    scene: str  # canonical JSON
    attempt: int
    fault: str | None = None  # test-only (TEXGEN_FAULT_INJECTION)
    cached: Any = None  # a CachedSource: a cache hit to compare (DESIGN §25)


@dataclass(frozen=True)
class Stop:
    pass


# -- worker → pool


@dataclass(frozen=True)
class Ready:
    pid: int
    gl_renderer: str
    gl_limits: dict[str, int] = field(default_factory=dict)  # GL_MAX_* (DESIGN §28)


@dataclass(frozen=True)
class Broken:
    """The worker could not create its GL context."""

    error: str


@dataclass(frozen=True)
class Progress:
    job_id: str
    done: int
    total: int


@dataclass(frozen=True)
class Finished:
    job_id: str
    status: str  # succeeded | cancelled | failed
    report: dict[str, Any] | None = None
    error: dict[str, Any] | None = None


FromWorker = Ready | Broken | Progress | Finished
