"""Writing float64 values into a program's uniforms. A uniform the program lacks is an error:
a misspelt or optimised-away name would otherwise render a wrong image silently."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import moderngl
import numpy as np


class MissingUniformError(KeyError):
    """The program has no active uniform of that name."""


def write_uniform(program: moderngl.Program, name: str, value: Any) -> None:
    """Set a uniform from a float64 value (matrices column-major, as float32)."""
    member = program.get(name, None)
    if not isinstance(member, moderngl.Uniform):
        raise MissingUniformError(f"the program has no uniform {name!r}")
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 2:
        member.write(np.ascontiguousarray(arr.T, dtype=np.float32).tobytes())
    elif arr.ndim == 1:
        member.value = tuple(float(x) for x in arr)
    else:
        member.value = value


def write_uniforms(program: moderngl.Program, values: Mapping[str, Any], suffix: str = "") -> None:
    """``u_{name}{suffix}`` = value for each entry (suffix: a layer's index)."""
    for name, value in values.items():
        write_uniform(program, f"u_{name}{suffix}", value)
