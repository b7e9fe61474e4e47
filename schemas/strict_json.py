"""JSON text with each key at most once per object (RFC 8259 §4 leaves duplicates to the
parser; Python's ``json`` and pydantic both keep the last one, so ``{"effect": "matrix",
"effect": "projector"}`` would be read as a projector by one reader and perhaps a matrix by
another). Every request body the service reads goes through here before it is validated.

The check is one pass of the standard library's C parser, the object hook comparing each
object's key count with its pair count; only when a duplicate is found is the text read again,
keeping every pair, to name the first duplicate (in document order) by its JSON pointer.
``NaN`` and ``Infinity`` literals are let through: validation rejects them with their pointer.
"""

from __future__ import annotations

import json
from typing import Any

from schemas.errors import SceneError, escape


class _DuplicateKeyError(Exception):
    """Raised by the object hook: an object names a key twice (where is found afterwards)."""


def _unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    obj = dict(pairs)
    if len(obj) != len(pairs):
        raise _DuplicateKeyError
    return obj


class _Pairs(list[tuple[str, Any]]):
    """An object as read, every pair kept in order (the second reading's object hook)."""


def _decode(text: str | bytes, hook: Any) -> Any:
    """``json.loads`` with ``hook`` for objects. An integer too long for ``int()`` (more than
    ``sys.get_int_max_str_digits()`` digits) is kept as its text, so it is left to validation
    instead of failing the read."""
    try:
        return json.loads(text, object_pairs_hook=hook)
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise
    except ValueError:
        return json.loads(text, object_pairs_hook=hook, parse_int=str)


def _first_duplicate(node: Any, path: str = "") -> str | None:
    """The JSON pointer of the first key that repeats in its object, in document order."""
    if isinstance(node, _Pairs):
        seen: set[str] = set()
        for key, value in node:
            ptr = f"{path}/{escape(key)}"
            if key in seen:
                return ptr
            seen.add(key)
            found = _first_duplicate(value, ptr)
            if found is not None:
                return found
    elif isinstance(node, list):
        for i, value in enumerate(node):
            if isinstance(value, list):  # a _Pairs is a list too
                found = _first_duplicate(value, f"{path}/{i}")
                if found is not None:
                    return found
    return None


def _duplicate_error(text: str | bytes) -> SceneError:
    try:
        ptr = _first_duplicate(_decode(text, _Pairs))
    except RecursionError:  # nested nearly as deep as the parser goes: unplaced
        ptr = None
    if ptr is None:
        return SceneError.at("", "duplicate key: a key may appear once per object")
    key = ptr.rsplit("/", 1)[-1].replace("~1", "/").replace("~0", "~")
    return SceneError.at(ptr, f"duplicate key {json.dumps(key)}: a key may appear once per object")


def check_unique_keys(text: str | bytes) -> None:
    """Raise ``SceneError`` at the JSON pointer of the first duplicated key of ``text`` (e.g.
    ``/layers/0/effect``), saying "duplicate key". Text that is not JSON passes: the caller's
    parser reports it, in its own words."""
    try:
        _decode(text, _unique)
    except _DuplicateKeyError:
        raise _duplicate_error(text) from None
    except (ValueError, RecursionError):  # not JSON (or nested past Python's stack)
        return


def loads(text: str | bytes) -> Any:
    """``json.loads`` refusing duplicate keys (``SceneError`` at the duplicate, as
    ``check_unique_keys``) and text that is not JSON (``SceneError`` at ``""``)."""
    try:
        return _decode(text, _unique)
    except _DuplicateKeyError:
        raise _duplicate_error(text) from None
    except (ValueError, RecursionError) as exc:
        raise SceneError.at("", f"not valid JSON: {exc}") from None
