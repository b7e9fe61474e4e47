"""The strings a request names things with: texture names and job labels (DESIGN §4, §18).
Each is bounded in length and plain (no control, bidi or other invisible characters), so it
reads the same in a JSON pointer, a log line, a glTF file or a job list as in the request; the
bounds are ``pattern``/``maxLength`` in the JSON Schema (``propertyNames`` for a dict's keys,
see ``KeysBounded``), so generated clients and fuzzers keep to them.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import Field, GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import core_schema

from schemas.base import fail


@dataclass(frozen=True)
class Bounded:
    """A string's annotation: at most ``max_length`` characters, matching ``pattern``. An
    error says what is allowed in words (``allowed``); the JSON Schema states both bounds."""

    max_length: int
    pattern: str
    allowed: str

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_after_validator_function(self.check, handler(source))

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        doc = handler(schema)
        doc.update(maxLength=self.max_length, pattern=self.pattern)
        return doc

    def check(self, value: str) -> str:
        if len(value) > self.max_length:
            raise fail(f"must be at most {self.max_length} characters, not {len(value)}")
        if _compiled(self.pattern).fullmatch(value) is None:
            raise fail(f"must be {self.allowed}")
        return value


@functools.cache
def _compiled(pattern: str) -> re.Pattern[str]:
    return re.compile(pattern)


NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"
TextureName = Annotated[
    str,
    Bounded(64, NAME_PATTERN, "letters, digits, '.', '_' and '-', starting with a letter or digit"),
    Field(description="1 to 64 of A-Z a-z 0-9 . _ -, starting with a letter or digit"),
]
"""A texture's name: a key of ``textures``, and every reference to one (a layer's
``texture``, a cube map's faces, a conversion's ``convert``)."""

MAX_LABELS = 16
LABEL_KEY_PATTERN = r"^[a-z0-9][a-z0-9_.-]{0,31}$"
# Any character but C0/C1 controls, the soft hyphen, the Arabic letter mark, the Mongolian
# vowel separator, zero-width characters and bidi marks, line/paragraph separators, bidi
# embeddings and overrides, the word joiner, invisible operators and bidi isolates, and the
# BOM; at most 64 characters. (Escapes that Python's re, Rust's regex and ECMA-262 all read.)
LABEL_VALUE_PATTERN = (
    r"^[^\x00-\x1f\x7f-\x9f\u00ad\u061c\u180e\u200b-\u200f\u2028-\u202e\u2060-\u206f\ufeff]"
    r"{0,64}$"
)
LabelKey = Annotated[
    str,
    Bounded(
        32,
        LABEL_KEY_PATTERN,
        "lower-case letters, digits, '_', '.' and '-', starting with a letter or digit",
    ),
]
LabelValue = Annotated[
    str, Bounded(64, LABEL_VALUE_PATTERN, "printable text (no control or bidi characters)")
]


@dataclass(frozen=True)
class KeysBounded:
    """A ``dict`` field's annotation for keys with a ``pattern``: its JSON Schema states the
    key's bounds as ``propertyNames`` and the values' schema as ``additionalProperties``.
    (pydantic writes the pattern as ``patternProperties``, which lets any other key through
    unchecked.)"""

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        doc = handler(schema)
        target = handler.resolve_ref_schema(doc)
        patterns: dict[str, Any] = target.pop("patternProperties", {})
        for pattern, values in patterns.items():
            target["additionalProperties"] = values
            target.setdefault("propertyNames", {})["pattern"] = pattern
        return doc


Labels = Annotated[
    dict[LabelKey, LabelValue],
    Field(
        max_length=MAX_LABELS,
        description=f"at most {MAX_LABELS} labels, for listing jobs (GET /v1/jobs?label=k:v);"
        " not render input: two scenes that differ only in labels share a result",
    ),
    KeysBounded(),
]
"""A scene's labels: metadata of the job, not of the render."""
