"""Sweeps (DESIGN §16): a scene and the values to vary at JSON pointers into it; the cells
are their cartesian product (at most ``MAX_CELLS``), each a scene validated on its own."""

from __future__ import annotations

import copy
import itertools
import json
from typing import Annotated, Any

from pydantic import Field, JsonValue, ValidationError, model_validator

from schemas.base import Strict, fail
from schemas.errors import FieldError, SceneError, escape, from_validation_error
from schemas.limits import Limits
from schemas.scene import Scene, canonical, parse_scene
from schemas.strict_json import check_unique_keys

MAX_CELLS = 64
Pointer = Annotated[
    str,
    Field(
        pattern=r"^(/[^/]*)+$",
        max_length=512,
        description="a JSON pointer (RFC 6901) into the scene, to a value that exists there",
    ),
]


class Vary(Strict):
    pointer: Pointer
    values: list[JsonValue] = Field(min_length=1, max_length=MAX_CELLS)


class SweepRequest(Strict):
    """``POST /v1/sweeps``: one job per combination of the values."""

    scene: dict[str, JsonValue] = Field(description="a scene (see POST /v1/jobs)")
    vary: list[Vary] = Field(min_length=1, max_length=4)

    @model_validator(mode="after")
    def _cells(self) -> SweepRequest:
        n = 1
        for v in self.vary:
            n *= len(v.values)
        if n > MAX_CELLS:
            raise fail(f"{n} combinations exceed the limit of {MAX_CELLS}", "vary")
        pointers = [v.pointer for v in self.vary]
        if len(set(pointers)) != len(pointers):
            raise fail("must not vary one pointer twice", "vary")
        return self


def tokens(pointer: str) -> list[str]:
    return [t.replace("~1", "/").replace("~0", "~") for t in pointer.split("/")[1:]]


def set_at(doc: Any, pointer: str, value: Any) -> None:
    """Replace the value at ``pointer`` (it must exist); ``KeyError`` naming why if not."""
    parts = tokens(pointer)
    node = doc
    for k, token in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(node, dict):
            if token not in node:
                raise KeyError(f"the scene has no {'/' + '/'.join(map(escape, parts[: k + 1]))}")
            if last:
                node[token] = value
            node = node[token]
        elif isinstance(node, list):
            if not token.isdigit() or int(token) >= len(node):
                raise KeyError(f"{token!r} is not an index of an array of {len(node)}")
            if last:
                node[int(token)] = value
            node = node[int(token)]
        else:
            raise KeyError(f"{'/' + '/'.join(map(escape, parts[:k]))} is not an object or array")


def combinations(request: SweepRequest) -> list[list[tuple[str, Any]]]:
    """Every cell's (pointer, value) pairs, the last pointer varying fastest."""
    lists = [[(v.pointer, value) for value in v.values] for v in request.vary]
    return [list(cell) for cell in itertools.product(*lists)]


def label(cell: list[tuple[str, Any]]) -> str:
    """A cell's values, as its contact-sheet label: ``fov_y_deg=12, mode="normal"``."""
    return ", ".join(f"{tokens(p)[-1]}={json.dumps(v)}" for p, v in cell)


def with_png(scene: Scene) -> Scene:
    """The scene with PNG frames, which the contact sheet is made of."""
    if "png" in scene.output.formats:
        return scene
    out = scene.output.model_copy(update={"formats": ["png", *scene.output.formats]})
    return scene.model_copy(update={"output": out})


def cell_scenes(request: SweepRequest, limits: Limits | None = None) -> list[Scene]:
    """Each cell's scene, validated, with PNG frames (``with_png``). A pointer names a value
    of the scene as given or, when the scene is valid as given, of its canonical form
    (defaults included). ``SceneError``
    with pointers into the request: a pointer that names nothing is ``/vary/k/pointer``; an
    error at the varied value is ``/vary/k/values/j``; any other in the scene is
    ``/scene/…``, saying which cell."""
    try:  # a valid base scene has every default written: a pointer may name one
        base: Any = json.loads(canonical(parse_scene(request.scene, limits)))
    except SceneError:  # else the varied values may be what makes it valid
        base = request.scene
    scenes = []
    for cell in combinations(request):
        doc = copy.deepcopy(base)
        for k, (ptr, value) in enumerate(cell):
            try:
                set_at(doc, ptr, value)
            except KeyError as exc:
                raise SceneError.at(f"/vary/{k}/pointer", str(exc.args[0])) from None
        try:
            scenes.append(with_png(parse_scene(doc, limits)))
        except SceneError as exc:
            raise SceneError([_in_request(e, request, cell) for e in exc.errors]) from None
    return scenes


def _in_request(e: FieldError, request: SweepRequest, cell: list[tuple[str, Any]]) -> FieldError:
    for k, (ptr, value) in enumerate(cell):
        if e.pointer == ptr or e.pointer.startswith(ptr + "/"):
            j = request.vary[k].values.index(value)
            return FieldError(f"/vary/{k}/values/{j}", e.message)
    return FieldError("/scene" + e.pointer, f"in the cell {label(cell)}: {e.message}")


def parse_sweep(data: Any) -> SweepRequest:
    """Validate a decoded JSON document (as ``parse_sweep_json`` validates its text)."""
    return _validate_json(json.dumps(data))  # a decoded document has no duplicate keys


def parse_sweep_json(text: str | bytes) -> SweepRequest:
    """Validate a sweep request's JSON text; ``SceneError`` naming every bad field, and a
    key given twice in an object (``schemas.strict_json``), in the scene too."""
    check_unique_keys(text)
    return _validate_json(text)


def _validate_json(text: str | bytes) -> SweepRequest:
    try:
        return SweepRequest.model_validate_json(text)
    except ValidationError as exc:
        raise from_validation_error(exc) from None
