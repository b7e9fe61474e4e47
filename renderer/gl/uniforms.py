"""Writing float64 values into a program's uniforms, by name, through one helper (DESIGN §10,
§24). A name that the program's *source* does not declare is an error: a misspelt name would
otherwise render a wrong image silently. A declared uniform that the driver's compiler made
inactive (unused after linking — which ones differs between Mesa, NVIDIA and AMD) is skipped:
nothing reads it, so nothing can be wrong.

Every program is built through ``renderer.gl.programs.link``, which records the names its
source declares (``declared_uniforms``) on the program (``program.extra``)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import moderngl
import numpy as np

F32_MAX = float(np.finfo(np.float32).max)


class MissingUniformError(KeyError):
    """The program's source declares no uniform of that name."""


_COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.DOTALL)
_DECLARATION = re.compile(r"\buniform\b([^;{}]*);")
_BRACKETS = re.compile(r"\[[^\]]*\]")


def declared_uniforms(*sources: str) -> frozenset[str]:
    """The names of the uniforms that GLSL ``sources`` declare (``uniform [qualifiers] type
    a[, b[2]];``; layout qualifiers before ``uniform``; comments ignored)."""
    names: set[str] = set()
    for source in sources:
        for match in _DECLARATION.finditer(_COMMENT.sub(" ", source)):
            parts = _BRACKETS.sub(" ", match.group(1)).split(",")
            first = parts[0].split("=")[0].split()
            if len(first) >= 2:  # a type, then the name
                names.add(first[-1])
            for part in parts[1:]:
                words = part.split("=")[0].split()
                if words:
                    names.add(words[0])
    return frozenset(names)


def declared(program: moderngl.Program) -> frozenset[str]:
    """The uniform names ``program``'s source declares (recorded when it was linked)."""
    names = program.extra
    if not isinstance(names, frozenset):
        raise TypeError("a program not built by renderer.gl.programs.link has no declarations")
    return names


def declares(program: moderngl.Program, name: str) -> bool:
    """Whether ``program``'s source declares the uniform ``name`` (active or not)."""
    return name in declared(program)


def write_uniform(program: moderngl.Program, name: str, value: Any) -> None:
    """Set a uniform from a float64 value (matrices column-major, as float32, saturated at
    float32's largest finite value: never an infinity in a shader); skipped where the
    compiler made it inactive, an error where the source does not declare it."""
    member = program.get(name, None)
    if not isinstance(member, moderngl.Uniform):
        if declares(program, name):
            return  # inactive: the compiler removed it as unused
        raise MissingUniformError(f"the program's source declares no uniform {name!r}")
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 2:
        member.write(np.ascontiguousarray(_f32(arr).T).tobytes())
    elif arr.ndim == 1:
        member.value = tuple(float(x) for x in _f32(arr))
    elif isinstance(value, float):
        member.value = float(_f32(arr))
    else:
        member.value = value  # an int: a unit, a count


def _f32(arr: np.ndarray) -> np.ndarray:
    out: np.ndarray = np.clip(arr, -F32_MAX, F32_MAX).astype(np.float32)
    return out


def write_uniforms(program: moderngl.Program, values: Mapping[str, Any], suffix: str = "") -> None:
    """``u_{name}{suffix}`` = value for each entry (suffix: a layer's index)."""
    for name, value in values.items():
        write_uniform(program, f"u_{name}{suffix}", value)
