"""A render-test suite on disk (DESIGN §25): ``DIR/<case>.json`` (a scene, optionally with
``expect`` tolerances and no references) and ``DIR/<case>/frame_NNNN.png|exr`` (the
approved frames); ``DIR/<case>@<renderer-key>/``, where it exists, replaces ``DIR/<case>/``
as a whole for that renderer.

A scene may name files beside it: ``{"file": "meshes/spot.obj"}`` as its ``mesh`` (the
format from the suffix, or ``"format"``) or as a texture's image, relative to the case's
JSON file. Run locally they are inlined as ``data``; on a service they are uploaded assets.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from schemas.errors import SceneError, from_validation_error
from schemas.expect import Expect, FrameComparison

REFERENCE_KINDS = ("png", "exr")
ANY_ASSET = "0" * 64  # the references' stand-in while only the tolerances are validated


class SuiteError(Exception):
    """Bad input: no suite, a case that is not a JSON object, an ``expect`` that is invalid."""


@dataclass
class Case:
    name: str
    path: Path  # DIR/<case>.json
    scene: dict[str, Any]  # without expect
    tolerances: dict[str, Any]  # expect without references
    references: Path  # the folder in use: DIR/<case>@<key>/ or DIR/<case>/
    frames: int = 1
    found: dict[int, Path] = field(default_factory=dict)  # frame → its reference file

    def expect(self, frames: list[int]) -> Expect:
        """The case's tolerances with references for ``frames`` (stand-ins)."""
        refs = {str(k): {"asset": ANY_ASSET} for k in frames or [0]}
        return Expect.model_validate({**self.tolerances, "references": refs})


def reference_dir(suite: Path, case: str, key: str | None) -> Path:
    """``<case>@<key>/`` when it exists for this renderer, else ``<case>/``."""
    if key:
        special = suite / f"{case}@{key}"
        if special.is_dir():
            return special
    return suite / case


def references_in(folder: Path, frames: int) -> dict[int, Path]:
    """Frame → its reference (a PNG where both a PNG and an EXR are there)."""
    found: dict[int, Path] = {}
    for k in range(frames):
        for kind in REFERENCE_KINDS:
            p = folder / f"frame_{k:04d}.{kind}"
            if p.is_file():
                found[k] = p
                break
    return found


def _tolerances(doc: dict[str, Any], where: Path) -> dict[str, Any]:
    raw = doc.pop("expect", None) or {}
    if not isinstance(raw, dict):
        raise SuiteError(f"{where}: /expect: must be an object")
    raw = {k: v for k, v in raw.items() if k != "references"}
    try:
        Expect.model_validate({**raw, "references": {"0": {"asset": ANY_ASSET}}})
    except ValidationError as exc:
        errs = from_validation_error(exc).errors
        raise SuiteError(
            "; ".join(f"{where}: /expect{e.pointer}: {e.message}" for e in errs)
        ) from None
    return raw


def load(suite: Path, key: str | None, frame_count: Callable[[dict[str, Any]], int]) -> list[Case]:
    """Every case of the suite, sorted by name; ``frame_count`` (the scene parsed) tells
    how many frames a case has. Raises ``SuiteError`` on bad input."""
    if not suite.is_dir():
        raise SuiteError(f"{suite}: no such directory")
    cases = []
    for path in sorted(suite.glob("*.json")):
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise SuiteError(f"{path}: not a JSON document: {exc}") from None
        if not isinstance(doc, dict):
            raise SuiteError(f"{path}: a case is a scene, a JSON object")
        tolerances = _tolerances(doc, path)
        case = Case(path.stem, path, doc, tolerances, reference_dir(suite, path.stem, key))
        try:
            case.frames = frame_count(inline_files(doc, path.parent))
        except SceneError as exc:
            msg = "; ".join(f"{path}: {e.pointer}: {e.message}" for e in exc.errors)
            raise SuiteError(msg) from None
        except SuiteError as exc:  # a file it names is not there
            raise SuiteError(f"{path}: {exc}") from None
        case.found = references_in(case.references, case.frames)
        cases.append(case)
    if not cases:
        raise SuiteError(f"{suite}: no <case>.json in it")
    return cases


Resolver = Callable[[Path, str | None], dict[str, Any]]
"""A file named in a scene (its path, its mesh format or None for an image) → what replaces
``{"file": …}``."""


def replace_files(doc: Any, base: Path, resolve: Resolver, at: str = "") -> Any:
    """A copy of ``doc`` with every ``{"file": p[, "format": f]}`` replaced by ``resolve``."""
    if isinstance(doc, dict):
        if isinstance(doc.get("file"), str) and set(doc) <= {"file", "format"}:
            path = (base / doc["file"]).resolve()
            if not path.is_file():
                raise SuiteError(f"{at or '/'}: no file {path}")
            fmt = doc.get("format") or (path.suffix.lstrip(".").lower() if at == "/mesh" else None)
            return resolve(path, fmt)
        return {k: replace_files(v, base, resolve, f"{at}/{k}") for k, v in doc.items()}
    if isinstance(doc, list):
        return [replace_files(v, base, resolve, f"{at}/{i}") for i, v in enumerate(doc)]
    return doc


def inline_files(doc: dict[str, Any], base: Path) -> dict[str, Any]:
    """The scene with its files inlined as base64 ``data``."""

    def data(path: Path, fmt: str | None) -> dict[str, Any]:
        out: dict[str, Any] = {"data": base64.b64encode(path.read_bytes()).decode()}
        if fmt is not None:
            out["format"] = fmt
        return out

    resolved: dict[str, Any] = replace_files(doc, base, data)
    return resolved


@dataclass
class Outcome:
    """One testcase: a case's frame, its verdict and figures, and the three images."""

    case: str
    frame: int
    verdict: str  # pass | warn | fail
    message: str
    comparison: FrameComparison | None = None
    new: Path | None = None
    reference: Path | None = None
    diff: Path | None = None
    written: bool = False  # --update wrote its reference
    seconds: float = 0.0  # its share of its case's run

    @property
    def name(self) -> str:
        return f"frame_{self.frame:04d}"


def figures(c: FrameComparison, metric: str) -> str:
    """A comparison in one line (the JUnit failure message, the console, the HTML)."""
    psnr = "∞" if c.psnr is None else f"{c.psnr:.2f}"
    return (
        f"{c.verdict}: {metric} mean {c.mean:.5f}, max {c.max:.5f}, p99 {c.p99:.5f};"
        f" {c.over_fail} of {c.pixels} pixels over fail ({c.share_over_fail:.3%}),"
        f" {c.over_warn} over warn; PSNR {psnr} dB"
    )


def failed_to_render(case: Case, message: str) -> list[Outcome]:
    return [Outcome(case.name, k, "fail", message) for k in range(case.frames)]


def compare_case(case: Case, out_dir: Path, background: tuple[float, ...]) -> list[Outcome]:
    """The case's new frames in ``out_dir`` against its references, here: each diff
    written as ``out_dir/diff_NNNN.png``."""
    from renderer.compare import compare_frame, read_pair, write_diff

    outcomes = []
    for k in range(case.frames):
        ref = case.found.get(k)
        kind = ref.suffix.lstrip(".") if ref is not None else "png"
        new = out_dir / f"frame_{k:04d}.{kind}"
        if ref is None:
            outcomes.append(Outcome(case.name, k, "fail", "no reference", new=new))
            continue
        expect = case.expect([k])
        bg = (*background, 0.0, 0.0, 0.0, 0.0)[:4]
        result = compare_frame(
            k, *read_pair(new, ref), expect, reference=str(ref),
            hdr=kind == "exr", background=bg,  # type: ignore[arg-type]
        )  # fmt: skip
        diff = out_dir / f"diff_{k:04d}.png"
        write_diff(diff, result.diff)
        c = result.comparison
        outcomes.append(
            Outcome(case.name, k, c.verdict, figures(c, expect.metric), c, new, ref, diff)
        )
    return outcomes
