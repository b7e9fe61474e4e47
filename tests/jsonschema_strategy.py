"""Hypothesis strategies for JSON documents from a JSON Schema — the subset pydantic writes
(``$ref``, ``anyOf``/``oneOf``, ``const``, ``enum``, objects with ``required`` and
``additionalProperties`` (keys drawn from ``propertyNames``), arrays with ``prefixItems``/
``items`` and their bounds, numbers and integers with their bounds, strings with ``pattern``
and ``maxLength``). hypothesis-jsonschema would do this, but its last release does not run on
current Hypothesis."""

from __future__ import annotations

import math
from typing import Any

from hypothesis import strategies as st

Schema = dict[str, Any]


def from_schema(root: Schema, *, max_list: int = 4) -> st.SearchStrategy[Any]:
    defs: dict[str, Schema] = root.get("$defs", {})

    def of(schema: Schema) -> st.SearchStrategy[Any]:
        if "$ref" in schema:
            return st.deferred(lambda: of(defs[schema["$ref"].rsplit("/", 1)[-1]]))
        if "const" in schema:
            return st.just(schema["const"])
        if "enum" in schema:
            return st.sampled_from(schema["enum"])
        for key in ("anyOf", "oneOf"):
            if key in schema:
                return st.one_of([of(s) for s in schema[key]])
        kind = schema.get("type")
        if kind == "object":
            return _object(schema)
        if kind == "array":
            return _array(schema)
        if kind == "integer":
            lo = schema.get("minimum", schema.get("exclusiveMinimum", -(2**31)) + 1)
            hi = schema.get("maximum", schema.get("exclusiveMaximum", 2**31) - 1)
            small = st.integers(max(lo, -8), min(hi, 64)) if max(lo, -8) <= min(hi, 64) else None
            wide = st.integers(lo, hi)
            return st.one_of(small, wide) if small is not None else wide
        if kind == "number":
            return _number(schema)
        if kind == "string":
            if "pattern" in schema:
                return st.from_regex(schema["pattern"], fullmatch=True)
            return st.text(max_size=min(schema.get("maxLength", 12), 12))
        if kind == "boolean":
            return st.booleans()
        if kind == "null":
            return st.none()
        return st.none()  # an empty schema: anything; null is a value

    def _number(schema: Schema) -> st.SearchStrategy[float | int]:
        lo = schema.get("minimum", schema.get("exclusiveMinimum"))
        hi = schema.get("maximum", schema.get("exclusiveMaximum"))
        floats = st.floats(
            min_value=lo,
            max_value=hi,
            exclude_min="exclusiveMinimum" in schema,
            exclude_max="exclusiveMaximum" in schema,
            allow_nan=False,
            allow_infinity=False,
        )
        a = math.ceil(lo) if lo is not None else -4
        b = math.floor(hi) if hi is not None else 4
        if "exclusiveMinimum" in schema and a == lo:
            a += 1
        if "exclusiveMaximum" in schema and b == hi:
            b -= 1
        a, b = max(a, -4), min(b, 4)
        return st.one_of(st.integers(a, b), floats) if a <= b else floats

    def _array(schema: Schema) -> st.SearchStrategy[list[Any]]:
        if "prefixItems" in schema:
            return st.tuples(*[of(s) for s in schema["prefixItems"]]).map(list)
        lo = schema.get("minItems", 0)
        hi = max(lo, min(schema.get("maxItems", max_list), max_list))
        items = of(schema.get("items", {}))
        return st.lists(items, min_size=lo, max_size=hi, unique=schema.get("uniqueItems", False))

    def _object(schema: Schema) -> st.SearchStrategy[dict[str, Any]]:
        props: dict[str, Schema] = schema.get("properties", {})
        required = set(schema.get("required", ()))
        fixed = {k: of(v) for k, v in props.items() if k in required}
        optional = {k: of(v) for k, v in props.items() if k not in required}
        extra = schema.get("additionalProperties")
        names = schema.get("propertyNames")  # bounded keys (texture names, labels)
        keys = of({"type": "string", **names}) if names else st.text(min_size=1, max_size=6)
        extras = (
            st.dictionaries(keys, of(extra), max_size=2) if isinstance(extra, dict) else st.just({})
        )
        return st.builds(
            lambda a, b, c: {**c, **a, **b},
            st.fixed_dictionaries(fixed),
            st.fixed_dictionaries({}, optional=optional),
            extras,
        )

    return of(root)
