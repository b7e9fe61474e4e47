"""A valid scene always renders (DESIGN §24), as a property: scenes drawn from the JSON
Schema (small sizes: ``RENDER``), each that passes validation and loads rendered on both
paths — ``frame_coherence: auto`` (the default) and ``off``. Neither raises, neither draws a
non-finite pixel or leaves a GL error, the re-shade never falls back, and both write the
same files, masks and coordinates, and no non-finite pixel (the encoder would count and zero
them).
Derandomised: CI draws the same scenes every run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from renderer.inputs import load_inputs
from renderer.render import render_scene
from schemas import parse_scene, scene_json_schema
from schemas.errors import SceneError
from schemas.limits import Limits
from schemas.scene import Scene
from tests.jsonschema_strategy import from_schema
from tests.unit.test_canonical import _bounded

RENDER = Limits(  # above every default (a default is validated too); ``tame`` shrinks sizes
    vertices=1000,
    triangles=1000,
    output_side=256,
    frames=3,
    layers=3,
    texture_side=512,
    builtin_subdivisions=4,
    body_bytes=4096,
)
# the numbers' range: wide, and yet the float64 composition of a few of them stays finite (a
# scale of 1e308 times a scroll of 1e308 is past float64; tests/stability proves the hard
# cases of DESIGN §8 on their own)
BOUND = 1e12
DRAWS = 150  # about half are valid scenes


TEXTURES = {
    "t": {"builtin": "uv-grid", "size": 16},
    "c": {"cube_faces": dict.fromkeys(("px", "nx", "py", "ny", "pz", "nz"), "t")},
}


def scenes() -> Any:
    """Scenes drawn from the scene's JSON Schema (every layer model, camera, model, frames,
    output, quality and report as the schema allows), on a builtin mesh and the textures
    ``t`` (2D) and ``c`` (a cube map) that the layers name — the schema cannot state that
    cross reference — with at least one layer; every number without a bound of its own
    within ±``BOUND``."""
    schema = scene_json_schema(RENDER)
    _bounded(schema, BOUND)
    defs = schema["$defs"]
    for name in ("MatrixLayer", "ProjectorLayer", "SphereMapLayer"):
        defs[name]["properties"]["texture"] = {"const": "t"}
    defs["EnvironmentLayer"]["properties"]["texture"] = {"enum": ["t", "c"]}
    props = dict(schema["properties"])
    props["mesh"] = {"$ref": "#/$defs/BuiltinMesh"}
    props["textures"] = {"const": TEXTURES}
    props["layers"] = {**props["layers"], "minItems": 1}
    del props["labels"]
    del props["expect"]  # a render test's references are the service's to check (§25)
    root = {**schema, "properties": props, "required": ["mesh", "textures", "layers"]}
    return from_schema(root)


def tame(doc: Any) -> Any:
    """What a draw may ask that is valid but slow on a software rasteriser, made cheap: a
    frame of at most 24² (× supersampling), builtin meshes and textures of at most 3
    subdivisions and 32², no xatlas unwrap, llvmpipe's own anisotropic filter (minutes a
    frame), a big depth map, the reference check."""
    if not isinstance(doc, dict):
        return doc
    output = doc.setdefault("output", {})
    if isinstance(output, dict):
        for side in ("width", "height"):
            output[side] = 4 + int(output.get(side, 20)) % 21
    if isinstance(doc.get("mesh"), dict):
        doc["mesh"]["subdivisions"] = min(doc["mesh"].get("subdivisions", 4), 3)
    for texture in (doc.get("textures") or {}).values():
        if isinstance(texture, dict) and isinstance(texture.get("size"), int):
            texture["size"] = min(texture["size"], 32)
    if isinstance(doc.get("mesh"), dict) and doc["mesh"].get("uvs") == "generate":
        del doc["mesh"]["uvs"]
    if isinstance(doc.get("quality"), dict):
        doc["quality"].pop("software_anisotropy", None)
    if isinstance(doc.get("report"), dict):
        doc["report"].pop("accuracy", None)
    for layer in doc.get("layers") or []:
        if isinstance(layer, dict) and isinstance(layer.get("occlusion"), dict):
            layer["occlusion"]["resolution"] = 32
    return doc


def animate(doc: Any, scroll: float | None) -> Any:
    """Most draws animate nothing, so they have one frame time and nothing to re-shade:
    with ``scroll``, a layer scrolls (the first matrix layer not given as a matrix, else a
    new one) over two frame times at least, so that a static view is drawn both ways."""
    if scroll is None or not isinstance(doc, dict) or not isinstance(doc.get("layers"), list):
        return doc
    frames = doc.get("frames")
    if not isinstance(frames, dict) or len(set(frames.get("times", [0.0, 0.0]))) < 2:
        doc["frames"] = {"times": [0.0, 0.4]}
    layers = doc["layers"]
    for layer in layers:
        if isinstance(layer, dict) and layer.get("effect") == "matrix" and "matrix" not in layer:
            layer["scroll_per_s"] = [scroll, scroll / 2]
            return doc
    if len(layers) < RENDER.layers:
        layers.append({"effect": "matrix", "texture": "t", "scroll_per_s": [scroll, 0.0]})
    return doc


def with_mode(scene: Scene, mode: str) -> Scene:
    knobs = scene.knobs().model_copy(update={"frame_coherence": mode})
    return scene.model_copy(update={"quality": knobs})


def render_both(scene: Scene, out: Path) -> dict[str, Any] | None:
    """Both paths' reports agree; None where both refused the scene with the same errors
    (a scene.glb asked of numbers float32 cannot hold: a clear error naming the field)."""
    reports: dict[str, Any] = {}
    for mode in ("auto", "off"):
        try:
            report = render_scene(with_mode(scene, mode), out / mode, limits=RENDER)
        except SceneError as exc:
            assert all(e.pointer for e in exc.errors), exc
            reports[mode] = [(e.pointer, e.message) for e in exc.errors]
            continue
        assert report["gl_error"] == "GL_NO_ERROR", mode
        assert report["work"]["coherence_fallback"] is None
        reports[mode] = report
    on, off = reports["auto"], reports["off"]
    if isinstance(off, list):
        assert on == off  # refused alike
        return None
    assert on["work"]["nonfinite_pixels"] == off["work"]["nonfinite_pixels"] == 0
    assert sorted(on["files"]) == sorted(off["files"])
    assert on["layers"] == off["layers"]
    if (out / "off" / "texcoords.npz").exists():
        with (
            np.load(out / "auto" / "texcoords.npz") as a,
            np.load(out / "off" / "texcoords.npz") as b,
        ):
            assert sorted(a.files) == sorted(b.files)
            for name in a.files:
                assert np.array_equal(a[name], b[name]), name
    return on


@pytest.mark.gl
def test_a_valid_scene_renders_on_both_paths(tmp_path: Path) -> None:
    rendered: list[dict[str, Any]] = []

    @settings(
        max_examples=DRAWS,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
    )
    @given(scenes(), st.one_of(st.none(), st.floats(0.05, 3.0)))
    def draw(doc: Any, scroll: float | None) -> None:
        try:
            scene = parse_scene(animate(tame(doc), scroll), RENDER)
            load_inputs(scene, RENDER)
        except SceneError:
            return  # not a valid scene (or bytes that do not decode): not this property
        report = render_both(scene, tmp_path / str(len(rendered)))
        if report is not None:
            rendered.append(report)

    draw()
    reshaded = sum(1 for r in rendered if r["work"]["frames_reshaded"])
    assert len(rendered) >= DRAWS // 4, f"only {len(rendered)} valid scenes drawn"
    # in the whole suite fewer draws re-shade (3-4 of ~60) than alone; not understood yet:
    # the floor only checks that the property reaches the re-shade at all
    assert reshaded >= 2, f"only {reshaded} of {len(rendered)} scenes re-shaded"
