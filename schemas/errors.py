"""Validation errors as JSON pointers (RFC 6901) and messages.

pydantic reports a location tuple; union members are tagged with names that start with ``~``
(see ``schemas.scene``) and are dropped here, so the pointer names only fields of the request.
A custom error may carry ``ctx["field"]`` (a field below its location, as a pointer path) and
``ctx["at"]`` (a path below that: ``"12/1"`` is row 12, column 1 of an array); both are appended.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

KEY = "[key]"  # the last part of pydantic's location of a bad dict key


@dataclass(frozen=True)
class FieldError:
    """One problem with a request: where (a JSON pointer) and why."""

    pointer: str
    message: str

    def as_dict(self) -> dict[str, str]:
        return {"pointer": self.pointer, "message": self.message}


class SceneError(Exception):
    """A scene that cannot be rendered because of what it says; carries every problem found."""

    def __init__(self, errors: Sequence[FieldError]) -> None:
        self.errors = list(errors)
        super().__init__("; ".join(f"{e.pointer}: {e.message}" for e in self.errors))

    @classmethod
    def at(cls, pointer: str, message: str) -> SceneError:
        return cls([FieldError(pointer, message)])


def escape(token: str | int) -> str:
    return str(token).replace("~", "~0").replace("/", "~1")


def pointer(loc: Iterable[str | int]) -> str:
    """The JSON pointer of a pydantic location, union tags dropped; a bad dict key (pydantic
    ends its location with ``"[key]"``) is pointed at as the member it names."""
    parts = [p for p in loc if not (isinstance(p, str) and p.startswith("~"))]
    if len(parts) > 1 and parts[-1] == KEY:
        parts.pop()
    return "/" + "/".join(map(escape, parts)) if parts else ""


def from_validation_error(exc: ValidationError) -> SceneError:
    errors: list[FieldError] = []
    for err in exc.errors(include_url=False):
        ptr = pointer(err["loc"])
        ctx: dict[str, Any] = err.get("ctx") or {}
        if ctx.get("field"):
            ptr = f"{ptr}/{ctx['field']}"
        if ctx.get("at"):
            ptr = f"{ptr}/{ctx['at']}"
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        errors.append(FieldError(ptr, msg))
    return SceneError(errors)
