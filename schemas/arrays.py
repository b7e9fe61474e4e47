"""Numeric arrays in requests, validated with numpy (fast for millions of values).

A bad row is reported with its index below the field's pointer (``/mesh/positions/12/1``).
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from numpy.typing import NDArray
from pydantic import PlainSerializer, PlainValidator, WithJsonSchema
from pydantic_core import PydanticCustomError


def _error(kind: str, message: str, at: str = "") -> PydanticCustomError:
    return PydanticCustomError(kind, message, {"at": at})


def _first_bad_row(value: list[Any], width: int) -> int | None:
    for i, row in enumerate(value):
        if not isinstance(row, list | tuple) or len(row) != width:
            return i
    return None


MAX_COORD = 1e30
"""Largest magnitude of a mesh array's number: the arrays go to the GPU as float32 (largest
3.4e38), so a bound well inside it keeps every product with a matrix finite."""


def _check_numbers(value: Any, width: int, integer: bool) -> NDArray[Any]:
    if isinstance(value, np.ndarray):
        arr = value
    else:
        if not isinstance(value, list | tuple):
            raise _error("array_type", f"must be a list of [{width} numbers] rows")
        bad = _first_bad_row(list(value), width)
        if bad is not None:
            raise _error("array_shape", f"row must hold exactly {width} numbers", str(bad))
        for i, row in enumerate(value):
            for j, x in enumerate(row):
                if isinstance(x, bool) or not isinstance(x, int | float):
                    raise _error("array_type", "must be a number", f"{i}/{j}")
                if integer and not (isinstance(x, int) or float(x).is_integer()):
                    raise _error("array_type", "must be an integer", f"{i}/{j}")
                if integer and abs(x) >= 2**31:
                    raise _error("array_type", "must be below 2^31", f"{i}/{j}")
                if isinstance(x, int) and abs(x) >= 2**1023:
                    raise _error("finite_number", "is too large for a float64", f"{i}/{j}")
        arr = np.asarray(value, dtype=np.int64 if integer else np.float64)
    if arr.ndim != 2 or (arr.size and arr.shape[1] != width):
        raise _error("array_shape", f"must have shape (n, {width})")
    arr = arr.reshape(-1, width)
    if not integer:
        finite = np.isfinite(arr)
        if not finite.all():
            i, j = np.argwhere(~finite)[0]
            raise _error(
                "finite_number", "must be a finite number (no NaN or Infinity)", f"{i}/{j}"
            )
        big = np.abs(arr) > MAX_COORD
        if big.any():
            i, j = np.argwhere(big)[0]
            raise _error(
                "number_range", f"must be within ±{MAX_COORD:g} (float32-safe)", f"{i}/{j}"
            )
    return arr


def _array_type(width: int, integer: bool) -> Any:
    item: dict[str, Any] = (
        {"type": "integer", "minimum": 0, "maximum": 2**31 - 1}
        if integer
        else {"type": "number", "minimum": -MAX_COORD, "maximum": MAX_COORD}
    )
    schema = {
        "type": "array",
        "items": {"type": "array", "items": item, "minItems": width, "maxItems": width},
    }
    return Annotated[
        NDArray[Any],
        PlainValidator(lambda v: _check_numbers(v, width, integer)),
        PlainSerializer(lambda a: a.tolist(), return_type=list),
        WithJsonSchema(schema),
    ]


Rows3 = _array_type(3, integer=False)
Rows2 = _array_type(2, integer=False)
Triangles = _array_type(3, integer=True)
