"""A usd read back through pxr and checked against the coordinate export (DESIGN §26):

- ``validate``: ``pxr.UsdValidation`` with every registered validator over the stage's time
  range (default values included); the errors (usd-core has no ``usdchecker``).
- ``check_transforms``: every ``UsdTransform2d``'s every time sample and its default value,
  applied to the primvar its reader names (``in · scale · rotate + translation``, rotation in
  degrees counter-clockwise), against the layer's exported coordinates at that frame, up to
  a whole-number shift per frame under repeat addressing (two under mirror); the default
  values are frame 0's.
- ``check_primvars``: the baked and raw primvars against the export.

The frame of a time code is computed here from the export's times and the stage's
``timeCodesPerSecond`` (the frame index where the times do not increase), not read from the
writer's notes."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdShade, UsdValidation

TOL = 1e-5
PERIOD = {"repeat": 1.0, "mirror": 2.0}

Compose = Callable[[np.ndarray, np.ndarray, float, np.ndarray], np.ndarray]


def compose(
    st: np.ndarray, scale: np.ndarray, rotation_deg: float, translation: np.ndarray
) -> np.ndarray:
    """UsdTransform2d: ``in · scale · rotate + translation`` on (n, 2) points."""
    r = np.radians(rotation_deg)
    c, s = np.cos(r), np.sin(r)
    p = st * scale
    return np.column_stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]]) + translation


def validate(stage: Usd.Stage) -> list[str]:
    """Every error and warning every registered validator reports, over the stage's time
    range and its default values."""
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    interval = Gf.Interval(stage.GetStartTimeCode(), stage.GetEndTimeCode())
    errors = context.Validate(stage, UsdValidation.ValidationTimeRange(interval, True))
    info = UsdValidation.ValidationErrorType.Info
    return [e.GetErrorAsString() for e in errors if e.GetType() != info]


def validator_count() -> int:
    return len(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())


def frame_codes(times: np.ndarray, tcps: float) -> np.ndarray:
    """Each frame's time code: its time × timeCodesPerSecond, or its index where the times
    do not increase strictly."""
    codes = np.asarray(times, dtype=np.float64) * tcps
    if len(codes) > 1 and not np.all(np.diff(codes) > 0):
        return np.arange(len(codes), dtype=np.float64)
    return codes


@dataclass
class Export:
    """The coordinate export (texcoords.npz) as read back."""

    times: np.ndarray
    layers: dict[int, np.ndarray]  # (F_i, V, C)

    @classmethod
    def load(cls, path: Any) -> Export:
        with np.load(path) as z:
            layers = {
                int(k[5:]): z[k].astype(np.float64)
                for k in z.files
                if k.startswith("layer") and k[5:].isdigit()
            }
            return cls(z["times"].astype(np.float64), layers)

    def at(self, i: int, frame: int) -> np.ndarray:
        c = self.layers[i]
        return c[frame if len(c) > 1 else 0]


class Written:
    """A written stage: its mesh, its shaders by layer, its notes."""

    def __init__(self, stage: Usd.Stage) -> None:
        self.stage = stage
        self.root = stage.GetDefaultPrim()
        meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
        assert len(meshes) == 1, meshes
        self.mesh = UsdGeom.Mesh(meshes[0])
        self.primvars = UsdGeom.PrimvarsAPI(self.mesh)
        self.shaders = [UsdShade.Shader(p) for p in stage.Traverse() if p.IsA(UsdShade.Shader)]
        self.notes: dict[str, Any] = dict(self.root.GetCustomDataByKey("texgen") or {})

    def primvar(self, name: str, when: Usd.TimeCode | None = None) -> np.ndarray:
        """A per-vertex primvar's values at ``when`` (default: its default value)."""
        pv = self.primvars.GetPrimvar(name)
        assert pv and pv.GetInterpolation() == UsdGeom.Tokens.vertex, name
        value = pv.Get(Usd.TimeCode.Default() if when is None else when)
        assert value is not None, f"{name} has no value at {when}"
        return np.asarray(value, dtype=np.float64)

    def primvar_samples(self, name: str) -> list[float]:
        return list(self.primvars.GetPrimvar(name).GetAttr().GetTimeSamples())

    def of_id(self, ident: str) -> list[UsdShade.Shader]:
        return [s for s in self.shaders if s.GetIdAttr().Get() == ident]

    def source(self, shader: UsdShade.Shader, name: str) -> UsdShade.Shader:
        (src,) = shader.GetInput(name).GetConnectedSources()[0]
        return UsdShade.Shader(src.source.GetPrim())

    def layer_of(self, shader: UsdShade.Shader) -> int:
        """The layer a node belongs to (``layer<i>_…``)."""
        return int(shader.GetPrim().GetName().split("_")[0][5:])

    def tcps(self) -> float:
        return float(self.stage.GetTimeCodesPerSecond())


def check_transforms(
    u: Written, export: Export, addresses: dict[int, str], order: Compose = compose
) -> dict[int, int]:
    """Every UsdTransform2d against the export (see the module), ``order`` composing its
    parameters; per layer, the number of (transform, time) pairs checked. ``addresses``:
    each layer's address mode."""
    codes = frame_codes(export.times, u.tcps())
    checked: dict[int, int] = {}
    for node in u.of_id("UsdTransform2d"):
        i = u.layer_of(node)
        checked.setdefault(i, 0)
        reader = u.source(node, "in")
        assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float2"
        varname = reader.GetInput("varname")
        assert varname.GetTypeName().type.typeName == "string"
        name = varname.Get()
        attrs = {n: node.GetInput(n).GetAttr() for n in ("translation", "rotation", "scale")}
        samples = sorted({t for a in attrs.values() for t in a.GetTimeSamples()})
        samples = sorted({*samples, *u.primvar_samples(name)})
        for t in samples:  # every sample is at a frame's time code
            assert np.any(codes == t), f"layer {i}: a sample at {t}, no frame there"
        for a in attrs.values():  # a default value, and it is frame 0's
            default = a.Get(Usd.TimeCode.Default())
            assert default is not None, f"layer {i}: {a.GetName()} has no default value"
            if a.GetNumTimeSamples():
                assert np.allclose(default, a.Get(Usd.TimeCode(codes[0])), atol=0), (
                    f"layer {i}: {a.GetName()}'s default is not frame 0's"
                )
        if u.primvar_samples(name):
            assert np.array_equal(u.primvar(name), u.primvar(name, Usd.TimeCode(codes[0])))
        keyed = [(k, Usd.TimeCode(c)) for k, c in enumerate(codes)] if samples else []
        for frame, when in [(0, Usd.TimeCode.Default()), *keyed]:
            t = np.asarray(attrs["translation"].Get(when), dtype=np.float64)
            r = float(attrs["rotation"].Get(when))
            s = np.asarray(attrs["scale"].Get(when), dtype=np.float64)
            got = order(u.primvar(name, when), s, r, t)
            want = export.at(i, frame)[:, :2]
            _close(got, want, PERIOD.get(addresses[i]), f"layer {i} frame {frame}")
            checked[i] += 1
    return checked


def _close(got: np.ndarray, want: np.ndarray, period: float | None, what: str) -> None:
    d = got - want
    if period is not None:  # one whole number of periods per frame, the same at every vertex
        shift = np.round(np.median(d, axis=0) / period) * period
        d = d - shift
    err = float(np.abs(d).max()) if len(d) else 0.0
    assert err <= TOL, f"{what}: off by {err}"


def check_primvars(u: Written, export: Export, addresses: dict[int, str]) -> set[int]:
    """The baked uv sets that no transform reads (a sphere map's, a static sheared
    matrix's), the raw (s, t, r, q) and the directions equal the export at frame 0 as float32
    (a baked matrix: up to whole periods, as ``check_transforms``); the layers checked."""
    checked = set()
    transformed = {u.source(n, "in").GetInput("varname").Get() for n in u.of_id("UsdTransform2d")}
    for pv in u.primvars.GetAuthoredPrimvars():
        name = pv.GetPrimvarName()
        if name == "st" or name in transformed:
            continue
        i = int(name.rsplit("_", 1)[1])
        codes = frame_codes(export.times, u.tcps())
        for t in u.primvar_samples(name):
            assert np.any(codes == t), f"{name}: a sample at {t}, no frame there"
        frames = range(len(export.layers[i])) if u.primvar_samples(name) else range(1)
        for k in frames:
            got = u.primvar(name, Usd.TimeCode(codes[k])).astype(np.float32)
            want = export.at(i, k)[:, : got.shape[1]].astype(np.float32)
            if not np.array_equal(got, want):
                _close(got.astype(np.float64), export.at(i, k)[:, : got.shape[1]],
                       PERIOD.get(addresses[i]), f"{name} frame {k}")  # fmt: skip
        assert np.array_equal(u.primvar(name), u.primvar(name, Usd.TimeCode(codes[0])))
        checked.add(i)
    return checked


def check(u: Written, export: Export, addresses: dict[int, str]) -> dict[int, int]:
    """Every layer re-composed by its transform or equal to the export as a primvar; per
    layer, the number of transforms checked (0: a primvar)."""
    composed = check_transforms(u, export, addresses)
    plain = check_primvars(u, export, addresses)
    assert not set(composed) & plain
    assert set(composed) | plain == set(addresses), (composed, plain, addresses)
    return {**composed, **dict.fromkeys(plain, 0)}


def layer_notes(u: Written) -> dict[int, dict[str, Any]]:
    layers = u.notes.get("layers", {})
    return {int(k[5:]): {**dict(v), "layer": json.loads(v["layer"])} for k, v in layers.items()}
