"""scene.usdz / scene.usda read back through pxr (DESIGN §26): every file the tests write
validates clean under every registered ``pxr.UsdValidation`` validator over its time range;
every UsdTransform2d's every time sample (and its default, frame 0's) re-composes, applied to
its primvar, to the exported coordinates (texcoords.npz); baked and raw primvars equal the
npz; the camera's lens is the scene's; the usdz opens from its own bytes. The checker is
tested too: a negated rotation, a dropped default and a swapped order of operations fail it.
Scenes: the built-in examples, and a product of matrix-layer variants (source × motion ×
address, with frame times that increase, start below zero, or do not increase)."""

from __future__ import annotations

import itertools
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from pxr import Ar, Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from renderer import example_scenes, export
from renderer import transforms as tf
from renderer.envmaps import equirect_st, rotate_y
from renderer.export.images import png
from renderer.inputs import load_inputs
from schemas import SceneError
from schemas.scene import Scene, parse_scene
from tests.scenes import LAYERS, full
from tests.unit.test_canonical import SMALL, scenes_from_schema
from tests.usd.read import (
    Export,
    Written,
    check,
    check_transforms,
    compose,
    frame_codes,
    layer_notes,
    validate,
    validator_count,
)

SPHERE = {"builtin": "sphere", "subdivisions": 2}


def write(doc: dict[str, Any], tmp: Path, fmt: str = "usdz") -> tuple[Written, Export, Scene, Path]:
    """The usd of a scene (numpy only: no GL) and its texcoords.npz, every frame; the stage
    validated clean."""
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    env_at = inputs.env_at if scene.orbit() is not None else None
    coords = export.compute(list(scene.layers), inputs.env, scene.times(), "f64", env_at=env_at)
    tmp.mkdir(parents=True, exist_ok=True)
    npz = tmp / "texcoords.npz"
    export.write_npz(npz, inputs.mesh.positions, scene.times(), coords)
    path = tmp / export.USD_FILES[fmt]
    export.write_usd(path, scene, inputs, coords)
    stage = Usd.Stage.Open(str(path))
    stage.Reload()  # a layer of this path may be open from an earlier write in this process
    assert validate(stage) == []
    return Written(stage), Export.load(npz), scene, path


def addresses(scene: Scene) -> dict[int, str]:
    return {i: layer.address for i, layer in enumerate(scene.layers)}


def test_the_validators_run() -> None:
    """The check itself: all of usd-core's validators are registered, and a stage without
    its metadata, with a primvar reader's varname as a token, fails them."""
    assert validator_count() >= 25
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/Root")
    material = UsdShade.Material.Define(stage, "/Root/M")
    reader = UsdShade.Shader.Define(stage, "/Root/M/st")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    assert material
    errors = validate(stage)
    assert any("MissingDefaultPrim" in e for e in errors)
    assert any("UpAxis" in e for e in errors)
    assert any("varname" in e for e in errors), errors


@pytest.mark.parametrize("fmt", ["usdz", "usda"])
@pytest.mark.parametrize("name", example_scenes.names())
def test_examples(name: str, fmt: str, tmp_path: Path) -> None:
    """Each built-in example (``texgen example NAME``), on a small mesh: valid, every layer
    re-composes or equals the export, every layer described, the camera's field of view."""
    doc = json.loads(example_scenes.text(name))
    doc["mesh"] = {**doc["mesh"], "subdivisions": 3}
    u, ex, scene, path = write(doc, tmp_path, fmt)
    checked = check(u, ex, addresses(scene))
    assert set(checked) == set(range(len(scene.layers)))
    assert sorted(layer_notes(u)) == list(range(len(scene.layers)))
    camera = UsdGeom.Camera(u.stage.GetPrimAtPath("/Texgen/Camera")).GetCamera(0)
    assert camera.GetFieldOfView(Gf.Camera.FOVVertical) == pytest.approx(
        scene.camera.fov_y_deg, abs=1e-4
    )
    assert camera.aspectRatio == pytest.approx(scene.output.width / scene.output.height)
    if fmt == "usda":  # its textures beside it, each a file the stage names
        folder = path.parent / "textures"
        files = {p.name for p in folder.iterdir()} if folder.is_dir() else set()
        assert files <= {f"{n}.png" for n in scene.textures}
        assert bool(files) == (name != "environment")  # a cube map: no texture a viewer reads


SOURCES = ["uv", "position_object", "normal_eye"]
MOTIONS: dict[str, dict[str, Any]] = {
    "static": {"offset": [0.3, -0.2], "rotate_deg": 35, "scale": [1.5, 0.75]},
    "moving": {"scale": [1.3, 0.8], "scroll_per_s": [0.73, -0.41], "rotate_deg_per_s": 250},
    "shear": {
        "matrix": [[1, 0.5, 0.25], [0.2, 1, 0], [0, 0, 1]],
        "scroll_per_s": [0.6, 0.3],
        "rotate_deg_per_s": 90,
    },
}
ADDRESSES = ["repeat", "mirror", "edge"]
TIMES = [[0.0, 0.4, 0.9, 1.7], [-1.25, -0.5, 2.0], [1.0, 0.0, 0.5]]
VARIANTS = list(itertools.product(SOURCES, MOTIONS, ADDRESSES))


def variant_scene(source: str, motion: str, address: str, k: int) -> dict[str, Any]:
    layer = {"effect": "matrix", "texture": "grid", "source": source, "address": address,
             **MOTIONS[motion]}  # fmt: skip
    return {
        "mesh": SPHERE,
        "model": {"rotate_deg": [10, 20, 30], "translate": [0.2, 0, 0]},
        "camera": {"eye": [0.5, 1, 3], "fov_y_deg": 35},
        "textures": {"grid": {"builtin": "uv-grid", "size": 16}},
        "layers": [layer, {**layer, "offset": [0.25, 0.5], "source": "uv", "combine": "add"}]
        if motion == "static"
        else [layer],
        "frames": {"times": TIMES[k % len(TIMES)]},
        "output": {"width": 40, "height": 30, "formats": ["usdz"]},
    }


@pytest.mark.parametrize(("source", "motion", "address"), VARIANTS)
def test_matrix_variants(source: str, motion: str, address: str, tmp_path: Path) -> None:
    """Source × motion × address, each with one of three frame-time patterns: every time
    sample and default re-composes; a moving layer has samples at every frame's code."""
    k = VARIANTS.index((source, motion, address))
    u, ex, scene, _ = write(variant_scene(source, motion, address, k), tmp_path)
    checked = check(u, ex, addresses(scene))
    frames = len(scene.times())
    if motion == "moving":  # the default and one per frame
        assert checked[0] == 1 + frames
        node = u.stage.GetPrimAtPath("/Texgen/Materials/texgen/layer0_transform")
        samples = UsdShade.Shader(node).GetInput("rotation").GetAttr().GetTimeSamples()
        assert samples == sorted(frame_codes(ex.times, u.tcps()).tolist())
    if motion == "shear" and source == "uv":  # the matrix baked into st_0, its motion on top
        assert u.primvars.GetPrimvar("st_0")
    assert u.stage.GetTimeCodesPerSecond() == 24.0


def _tamper(u: Written, layer: int, edit: Any) -> None:
    node = UsdShade.Shader(
        u.stage.GetPrimAtPath(f"/Texgen/Materials/texgen/layer{layer}_transform")
    )
    edit({n: node.GetInput(n).GetAttr() for n in ("translation", "rotation", "scale")})


def _every_value(attr: Usd.Attribute) -> list[Usd.TimeCode]:
    return [Usd.TimeCode.Default(), *(Usd.TimeCode(t) for t in attr.GetTimeSamples())]


def _negate_rotation(attrs: dict[str, Usd.Attribute]) -> None:
    r = attrs["rotation"]
    for when in _every_value(r):
        r.Set(-r.Get(when), when)


def _drop_default(attrs: dict[str, Usd.Attribute]) -> None:
    attrs["translation"].ClearDefault()


def _swap_order(attrs: dict[str, Usd.Attribute]) -> None:
    """The translation a writer would write that took USD's order for
    ``(in + translation) · scale · rotate``: (R · S)⁻¹ · o."""
    t, r, s = attrs["translation"], attrs["rotation"], attrs["scale"]
    for when in _every_value(t):
        angle = math.radians(r.Get(when))
        rs = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
        rs = rs @ np.diag(np.asarray(s.Get(when), dtype=np.float64))
        o = np.linalg.solve(rs, np.asarray(t.Get(when), dtype=np.float64))
        t.Set(Gf.Vec2f(*map(float, o)), when)


@pytest.mark.parametrize("edit", [_negate_rotation, _drop_default, _swap_order])
@pytest.mark.parametrize("motion", ["static", "moving"])
def test_the_checker_fails_a_broken_file(motion: str, edit: Any, tmp_path: Path) -> None:
    """Negative controls: the same file, once broken, fails the read-back check."""
    u, ex, scene, _ = write(variant_scene("uv", motion, "edge", 0), tmp_path)
    check_transforms(u, ex, addresses(scene))
    _tamper(u, 0, edit)
    with pytest.raises(AssertionError):
        check_transforms(u, ex, addresses(scene))


def test_the_checker_fails_another_order(tmp_path: Path) -> None:
    """Negative control: a checker that composes ``(in · rotate) · scale + translation``
    (rotation before scale) fails a correct file whose scale is not uniform."""

    def rotate_then_scale(st: Any, s: Any, r: float, t: Any) -> Any:
        return compose(compose(st, np.ones(2), r, np.zeros(2)), s, 0.0, t)

    u, ex, scene, _ = write(variant_scene("uv", "moving", "repeat", 0), tmp_path)
    with pytest.raises(AssertionError):
        check_transforms(u, ex, addresses(scene), order=rotate_then_scale)


def test_offsets_are_unwrapped_and_times_huge(tmp_path: Path) -> None:
    """Translations follow the scroll between samples (not wrapped back into [0, 1)), the
    first reduced; rotations turn the short way; huge times stay exact."""
    layer = {"effect": "matrix", "texture": "grid", "scroll_per_s": [0.75, 0.4],
             "rotate_deg_per_s": 170, "center": [0, 0]}  # fmt: skip
    times = [1e6, 1e6 + 0.5, 1e6 + 1.0, 1e6 + 1.5]
    doc = {**variant_scene("uv", "moving", "repeat", 0), "layers": [layer],
           "frames": {"times": times}}  # fmt: skip
    u, ex, scene, _ = write(doc, tmp_path)
    check(u, ex, addresses(scene))
    node = UsdShade.Shader(u.stage.GetPrimAtPath("/Texgen/Materials/texgen/layer0_transform"))
    t = node.GetInput("translation").GetAttr()
    r = node.GetInput("rotation").GetAttr()
    codes = t.GetTimeSamples()
    assert codes == pytest.approx([c * 24 for c in times])
    offsets = np.array([t.Get(c) for c in codes], dtype=np.float64)
    assert np.allclose(np.diff(offsets, axis=0), [[0.375, 0.2]] * 3, atol=1e-5)
    assert np.all((offsets[0] >= 0) & (offsets[0] < 1))
    angles = np.array([r.Get(c) for c in codes])
    assert np.allclose(np.diff(angles), 85.0, atol=1e-4)


def test_camera_projectors_and_turntable(assets: Path, tmp_path: Path) -> None:
    """The camera's lens and pose; a turntable as time samples of its transform (keyed at
    frame / fps: its frames are at one time); projectors as cameras of their frustum."""
    doc = {
        "mesh": SPHERE,
        "camera": {
            "eye": [0, 1, 3],
            "fov_y_deg": 50,
            "near": 0.5,
            "far": 40,
            "orbit": {"frames": 4},
        },
        "textures": {
            "grid": {"builtin": "uv-grid", "size": 16},
            "wide": {"builtin": "checker", "size": 16},
        },
        "layers": [
            {
                "effect": "projector",
                "texture": "grid",
                "eye": [1, 2, 2],
                "target": [0, 0, 0],
                "fov_y_deg": 30,
                "near": 0.2,
                "far": 9,
                "aspect": 2,
            },
            {
                "effect": "projector",
                "texture": "wide",
                "eye": [0, 3, 0.5],
                "target": [0, 0, 0],
                "projection": "orthographic",
                "height": 1.5,
            },
        ],
        "output": {"width": 64, "height": 32, "formats": ["usdz"]},
    }
    u, ex, scene, _ = write(doc, tmp_path)
    check(u, ex, addresses(scene))
    cam = UsdGeom.Camera(u.stage.GetPrimAtPath("/Texgen/Camera"))
    lens = cam.GetCamera(0)
    assert lens.GetFieldOfView(Gf.Camera.FOVVertical) == pytest.approx(50, abs=1e-4)
    assert lens.aspectRatio == pytest.approx(2.0)
    assert lens.clippingRange.min == pytest.approx(0.5)
    assert lens.clippingRange.max == pytest.approx(40)
    inputs = load_inputs(scene)
    for k in range(4):
        world = np.array(cam.ComputeLocalToWorldTransform(Usd.TimeCode(k))).T
        view = inputs.env_at(k).view
        assert np.allclose(world, np.linalg.inv(view), atol=1e-9), k
    xf = UsdGeom.Xformable(cam)
    assert xf.GetOrderedXformOps()[0].GetAttr().GetTimeSamples() == [0.0, 1.0, 2.0, 3.0]
    default = np.array(xf.GetLocalTransformation(Usd.TimeCode.Default())).T
    assert np.allclose(default, np.linalg.inv(inputs.env.view), atol=1e-9)
    perspective = UsdGeom.Camera(u.stage.GetPrimAtPath("/Texgen/Projectors/layer0"))
    p = perspective.GetCamera(Usd.TimeCode.Default())
    assert p.GetFieldOfView(Gf.Camera.FOVVertical) == pytest.approx(30, abs=1e-4)
    assert p.aspectRatio == pytest.approx(2.0)
    assert (p.clippingRange.min, p.clippingRange.max) == (pytest.approx(0.2), pytest.approx(9))
    pose = np.array(perspective.ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    assert np.allclose(pose, np.linalg.inv(tf.look_at([1, 2, 2], [0, 0, 0], [0, 1, 0])))
    prim = perspective.GetPrim()
    assert prim.GetAttribute("texgen:fov_y_deg").Get() == 30
    assert prim.GetAttribute("texgen:orthographic").Get() is False
    ortho = UsdGeom.Camera(u.stage.GetPrimAtPath("/Texgen/Projectors/layer1"))
    assert ortho.GetProjectionAttr().Get() == "orthographic"
    assert ortho.GetVerticalApertureAttr().Get() == pytest.approx(15.0)  # 1.5 units, in tenths
    assert ortho.GetHorizontalApertureAttr().Get() == pytest.approx(15.0)  # a square texture
    assert ortho.GetPrim().GetAttribute("texgen:height").Get() == 1.5


def test_matrix_camera_and_one_that_is_not(tmp_path: Path) -> None:
    view = tf.look_at([0, 1, 3], [0, 0, 0], [0, 1, 0])
    doc: dict[str, Any] = {
        "mesh": SPHERE,
        "camera": {"view": view.tolist(), "projection": tf.perspective(50, 2.0, 0.5, 20).tolist()},
        "output": {"width": 64, "height": 32, "formats": ["usdz"]},
    }
    u, _, _, _ = write(doc, tmp_path / "a")
    lens = UsdGeom.Camera(u.stage.GetPrimAtPath("/Texgen/Camera")).GetCamera(0)
    assert lens.GetFieldOfView(Gf.Camera.FOVVertical) == pytest.approx(50, abs=1e-4)
    assert lens.aspectRatio == pytest.approx(2)
    doc["camera"]["projection"] = tf.frustum(-0.1, 0.3, -0.1, 0.1, 0.5, 20).tolist()
    u, _, _, _ = write(doc, tmp_path / "b")
    assert not u.stage.GetPrimAtPath("/Texgen/Camera")
    assert any("not a USD camera" in n for n in u.notes["notes"])


def test_the_usdz_opens_from_its_own_bytes(tmp_path: Path) -> None:
    """The package alone, under another name in another folder: it opens, and its texture
    resolves inside it to the image Texgen samples (sRGB 8-bit, top row first)."""
    doc = json.loads(example_scenes.text("matrix"))
    doc["mesh"] = SPHERE
    _, _, scene, path = write(doc, tmp_path / "written")
    alone = tmp_path / "alone" / "copy.usdz"
    alone.parent.mkdir()
    alone.write_bytes(path.read_bytes())
    shutil.rmtree(tmp_path / "written")
    stage = Usd.Stage.Open(str(alone))
    assert validate(stage) == []
    node = UsdShade.Shader(stage.GetPrimAtPath("/Texgen/Materials/texgen/layer0_texture"))
    resolved = node.GetInput("file").Get().resolvedPath
    assert resolved.startswith(str(alone) + "[") and resolved.endswith("grid.png]")
    asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
    data = bytes(memoryview(asset.GetBuffer()))
    inputs = load_inputs(scene)
    assert data == png(inputs.textures["grid"])[0]


def test_environment_as_a_dome_light(tmp_path: Path) -> None:
    """An equirect environment: its directions as primvars:texgen_dir_i, and a latlong
    DomeLight turned so that OpenEXR's latlong lookup (USD's dome) of each direction, seen
    in the dome's own space, is Texgen's (s, t)."""
    doc = {
        "mesh": SPHERE,
        "textures": {"pano": {"builtin": "uv-grid", "size": 32}},
        "layers": [{"effect": "environment", "texture": "pano", "rotate_y_deg": 40}],
        "output": {"width": 32, "height": 32, "formats": ["usdz"]},
    }
    u, ex, scene, _ = write(doc, tmp_path)
    check(u, ex, addresses(scene))
    light = UsdLux.DomeLight(u.stage.GetPrimAtPath("/Texgen/Lights/layer0"))
    assert light.GetTextureFormatAttr().Get() == "latlong"
    to_world = np.array(light.ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T[:3, :3]
    rng = np.random.default_rng(7)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # Texgen: d_env = R_y(−θ) · d, then its equirect (s, t)
    d_env = d @ rotate_y(40).T  # R_y(−40°)
    want = equirect_st(d_env)
    local = d @ to_world  # world → the dome's space: the inverse (transpose) of its rotation
    lon = np.arctan2(local[:, 0], local[:, 2])  # OpenEXR: longitude 0 at +Z, π/2 at +X
    lat = np.arcsin(np.clip(local[:, 1], -1, 1))
    u_exr = 0.5 - lon / (2 * np.pi)  # x min is longitude +π
    v_exr = 0.5 + lat / np.pi  # t up (Texgen's t): latitude +π/2 at the image's top
    got = np.column_stack([u_exr, v_exr])
    diff = np.abs(got - want)
    diff[:, 0] = np.minimum(diff[:, 0], 1 - diff[:, 0])  # the wrap at s = 0 / 1
    assert diff.max() < 1e-9


def test_material_is_unlit_with_its_combine(tmp_path: Path) -> None:
    """diffuse 0 and no specular lobe; emissive from the first layer with its combine as
    scale and bias (modulate at strength ½ over a grey base: c(1 − k) + c·k·s); a second layer
    is in the file but described only, and the notes say so."""
    doc = variant_scene("uv", "static", "repeat", 0)
    doc["base_color"] = [0.5, 0.25, 1.0, 1.0]
    doc["layers"][0] = {**doc["layers"][0], "combine": "modulate", "strength": 0.5}
    u, _, _, _ = write(doc, tmp_path)
    surface = UsdShade.Shader(u.stage.GetPrimAtPath("/Texgen/Materials/texgen/surface"))
    assert tuple(surface.GetInput("diffuseColor").Get()) == (0, 0, 0)
    assert tuple(surface.GetInput("specularColor").Get()) == (0, 0, 0)
    assert surface.GetInput("useSpecularWorkflow").Get() == 1
    (source,) = surface.GetInput("emissiveColor").GetConnectedSources()[0]
    assert source.source.GetPrim().GetName() == "layer0_texture"
    tex = UsdShade.Shader(source.source.GetPrim())
    assert tuple(tex.GetInput("scale").Get()) == pytest.approx([0.25, 0.125, 0.5, 0.5])
    assert tuple(tex.GetInput("bias").Get()) == pytest.approx([0.25, 0.125, 0.5, 0.5])
    assert tex.GetInput("sourceColorSpace").Get() == "sRGB"
    assert (tex.GetInput("wrapS").Get(), tex.GetInput("wrapT").Get()) == ("repeat", "repeat")
    assert u.stage.GetPrimAtPath("/Texgen/Materials/texgen/layer1_texture")
    assert u.notes["exact_colour"] is False and "one surface texture" in u.notes["why_not_exact"]
    assert u.notes["emissive_layer"] == 0
    binding = UsdShade.MaterialBindingAPI(u.mesh.GetPrim()).ComputeBoundMaterial()[0]
    assert binding.GetPath() == "/Texgen/Materials/texgen"


def test_stage_metadata_and_mesh(tmp_path: Path) -> None:
    doc = variant_scene("uv", "moving", "repeat", 1)  # times −1.25 … 2.0
    doc["frames"] = {"count": 5, "fps": 10}
    u, _, scene, _ = write(doc, tmp_path)
    stage = u.stage
    assert UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 1
    assert stage.GetDefaultPrim().GetPath() == "/Texgen"
    assert stage.GetTimeCodesPerSecond() == 10
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 4)
    inputs = load_inputs(scene)
    mesh = inputs.mesh
    assert np.array_equal(
        np.asarray(u.mesh.GetPointsAttr().Get()), mesh.positions.astype(np.float32)
    )
    assert np.array_equal(np.asarray(u.mesh.GetFaceVertexIndicesAttr().Get()), mesh.indices.ravel())
    assert np.array_equal(u.primvar("st"), mesh.uvs.astype(np.float32))  # no flip
    model = np.array(UsdGeom.Xformable(u.mesh).GetLocalTransformation()).T
    assert np.allclose(model, inputs.env.model)


def test_beyond_float32_is_an_error_naming_the_field(tmp_path: Path) -> None:
    doc = {"mesh": SPHERE, "model": {"translate": [4e38, 0, 0]}, "output": {"formats": ["usdz"]}}
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    coords = export.compute(list(scene.layers), inputs.env, scene.times(), "f64")
    with pytest.raises(SceneError) as caught:
        export.write_usd(tmp_path / "scene.usdz", scene, inputs, coords)
    assert caught.value.errors[0].pointer == "/model"
    assert "float32" in caught.value.errors[0].message


@pytest.mark.parametrize("effect", sorted(LAYERS))
def test_full_option_scenes(effect: str, tmp_path: Path) -> None:
    """Every optional field given (tests/scenes.py, as the back-ends' every-option runs)."""
    doc = full(effect)
    doc["mesh"] = SPHERE
    u, ex, scene, _ = write(doc, tmp_path)
    check(u, ex, addresses(scene))


ENOUGH = 12


def test_scenes_drawn_from_the_schema(tmp_path: Path) -> None:
    """Any valid scene gives a valid usdz (scenes drawn from the JSON Schema, numbers within
    ±1e30), or an error naming the field float32 cannot hold."""
    written: list[int] = []

    @settings(
        max_examples=300, deadline=None, database=None, suppress_health_check=list(HealthCheck)
    )
    @given(scenes_from_schema(bound=1e30))
    def draw(doc: Any) -> None:
        if len(written) >= ENOUGH:
            return
        mesh = doc.get("mesh") if isinstance(doc, dict) else None
        if isinstance(mesh, dict) and mesh.get("uvs") == "generate":
            del mesh["uvs"]
        try:
            scene = parse_scene(doc, SMALL)
            inputs = load_inputs(scene, SMALL)
        except SceneError:
            return
        env_at = inputs.env_at if scene.orbit() is not None else None
        coords = export.compute(list(scene.layers), inputs.env, scene.times(), "f64", env_at=env_at)
        path = tmp_path / f"{len(written)}.usdz"
        try:
            export.write_usd(path, scene, inputs, coords)
        except SceneError as exc:
            assert all(e.pointer and "float32" in e.message for e in exc.errors), exc
            return
        assert validate(Usd.Stage.Open(str(path))) == [], doc
        written.append(1)

    draw()
    assert len(written) >= 6


def test_texgen_render_writes_the_usdz(tmp_path: Path) -> None:
    """``texgen render`` of the matrix example with usdz (and no frame format): scene.usdz
    and the report, no frame drawn; the file valid and re-composing to the npz it wrote."""
    from tests.unit.test_cli import texgen

    doc = json.loads(texgen("example", "matrix").stdout)
    doc["mesh"] = SPHERE
    doc["output"] = {**doc["output"], "width": 32, "height": 32, "formats": ["usdz", "usda"]}
    (tmp_path / "scene.json").write_text(json.dumps(doc))
    out = texgen("render", str(tmp_path / "scene.json"), "-o", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert {"scene.usdz", "scene.usda", "texcoords.npz"} <= set(report["files"])
    assert report["frames"]["rendered"] == 0
    assert report["timings_ms"]["usdz"] > 0
    for name in ("scene.usdz", "scene.usda"):
        stage = Usd.Stage.Open(str(tmp_path / "out" / name))
        assert validate(stage) == []
        u = Written(stage)
        ex = Export.load(tmp_path / "out" / "texcoords.npz")
        assert check(u, ex, {0: "repeat"}) == {0: 9}


def test_a_projector_bake_drives_the_surface(tmp_path: Path) -> None:
    """A usdz-only job (GL: the bake is rasterised) with a projector baked (output.bake): its
    bake is a texture inside the package on primvars:st, the surface's emissive source; the
    raw (s, t, r, q) travel too; no frame is drawn."""
    from renderer.render import render_scene

    doc = {
        "mesh": SPHERE,
        "textures": {"grid": {"builtin": "uv-grid", "size": 16}},
        "layers": [
            {
                "effect": "projector",
                "texture": "grid",
                "eye": [1, 2, 2],
                "target": [0, 0, 0],
                "combine": "replace",
            }
        ],
        "output": {
            "width": 32,
            "height": 32,
            "formats": ["usdz"],
            "texcoords": "npz",
            "bake": [{"layer": 0, "size": 16}],
        },
    }
    report = render_scene(parse_scene(doc), tmp_path)
    assert report["frames"]["rendered"] == 0
    stage = Usd.Stage.Open(str(tmp_path / "scene.usdz"))
    assert validate(stage) == []
    u = Written(stage)
    check(u, Export.load(tmp_path / "texcoords.npz"), {0: "border"})
    surface = UsdShade.Shader(stage.GetPrimAtPath("/Texgen/Materials/texgen/surface"))
    (source,) = surface.GetInput("emissiveColor").GetConnectedSources()[0]
    bake = UsdShade.Shader(source.source.GetPrim())
    assert bake.GetPrim().GetName() == "layer0_bake_texture"
    assert bake.GetInput("file").Get().resolvedPath.endswith("[textures/bake_layer0.png]")
    assert u.source(bake, "st").GetInput("varname").Get() == "st"
    assert layer_notes(u)[0]["primvar"] == "primvars:texgen_strq_0"


def test_wraps_and_a_border_colour_usd_cannot_hold(tmp_path: Path) -> None:
    """repeat / mirror / edge / border map to USD's repeat / mirror / clamp / black; a border
    colour other than black is a note, and the colour is not exact."""
    doc = variant_scene("uv", "static", "mirror", 0)
    doc["layers"][1] = {**doc["layers"][1], "address": "border", "border_color": [1, 0, 0, 1]}
    u, _, _, _ = write(doc, tmp_path)
    wraps = []
    for i in (0, 1):
        tex = UsdShade.Shader(u.stage.GetPrimAtPath(f"/Texgen/Materials/texgen/layer{i}_texture"))
        wraps.append((tex.GetInput("wrapS").Get(), tex.GetInput("wrapT").Get()))
    assert wraps == [("mirror", "mirror"), ("black", "black")]
    assert any("layer 1's border colour" in n for n in u.notes["notes"])
    doc["layers"][0]["address"] = "edge"
    u, _, _, _ = write(doc, tmp_path / "edge")
    tex = UsdShade.Shader(u.stage.GetPrimAtPath("/Texgen/Materials/texgen/layer0_texture"))
    assert tex.GetInput("wrapS").Get() == "clamp"


OTHER_LAYERS: dict[str, dict[str, Any]] = {
    **{f"sphere_map {m}": {"effect": "sphere_map", "texture": "grid", "mode": m}
       for m in ("normal", "reflection")},
    **{f"projector {p}": {"effect": "projector", "texture": "grid", "eye": [1, 2, 2],
                          "target": [0, 0, 0], "projection": p}
       for p in ("perspective", "orthographic")},
    **{f"environment {m} {v}": {"effect": "environment", "texture": "cube" if m == "cube"
                                else "grid", "mapping": m, "vector": v, "rotate_y_deg": 30}
       for m in ("equirect", "cube", "dual_paraboloid") for v in ("reflection", "normal")},
}  # fmt: skip


@pytest.mark.parametrize("orbit", [False, True])
@pytest.mark.parametrize("name", sorted(OTHER_LAYERS))
def test_other_effects_still_and_under_a_turntable(name: str, orbit: bool, tmp_path: Path) -> None:
    """Each other effect's variants × a still camera or a 3-frame turntable: valid; their
    primvars equal the npz at every frame (time-sampled where the view moves them, frame 0's
    as the default); an equirect environment is a dome, the others are not."""
    camera: dict[str, Any] = {"eye": [0.4, 0.8, 3]}
    if orbit:
        camera["orbit"] = {"frames": 3}
    doc = {
        "mesh": SPHERE,
        "camera": camera,
        "textures": {
            "grid": {"builtin": "uv-grid", "size": 16},
            "cube": {"convert": "grid", "from": "equirect", "to": "cube", "size": 8},
        },
        "layers": [OTHER_LAYERS[name]],
        "output": {"width": 24, "height": 24, "formats": ["usdz"]},
    }
    u, ex, scene, _ = write(doc, tmp_path)
    assert check(u, ex, addresses(scene)) == {0: 0}
    (primvar,) = [p.GetPrimvarName() for p in u.primvars.GetAuthoredPrimvars()
                  if p.GetPrimvarName() != "st"]  # fmt: skip
    moves = len(ex.layers[0]) > 1 and not np.array_equal(ex.layers[0][0], ex.layers[0][-1])
    assert bool(u.primvar_samples(primvar)) == moves
    # a projector, and an environment by its normal vector, have no view in them
    still = name.startswith("projector") or (name.startswith("environment") and "normal" in name)
    assert moves == (orbit and not still)
    domes = [p for p in u.stage.Traverse() if p.IsA(UsdLux.DomeLight)]
    assert len(domes) == (name.startswith("environment equirect"))


@pytest.mark.parametrize("fmt", ["usdz", "usda"])
def test_written_again_while_the_first_is_open(fmt: str, tmp_path: Path) -> None:
    """A second job into the same path while a stage of the first is still open in this
    process (USD's layer registry would refuse to create that layer again): written."""
    doc = variant_scene("uv", "moving", "repeat", 0)
    u, _, _, _ = write(doc, tmp_path, fmt)
    first = u.notes["layers"]["layer0"]["layer"]
    doc["layers"][0] = {**doc["layers"][0], "scroll_per_s": [0.1, 0.2]}
    again, _, _, _ = write(doc, tmp_path, fmt)  # reloaded: the second file's content
    assert json.loads(again.notes["layers"]["layer0"]["layer"])["scroll_per_s"] == [0.1, 0.2]
    assert json.loads(first)["scroll_per_s"] == [0.73, -0.41]


def test_a_usd_over_the_export_limit_is_refused_up_front(tmp_path: Path) -> None:
    """``texcoords_bytes`` bounds the usd's arrays too (before any work, naming
    /output/formats): the estimate is at least what the file holds — points, normals, st and
    each layer's set, its default and once per frame where a turntable moves it."""
    from renderer.export.coords import usd_bytes
    from renderer.inputs import check_export
    from schemas import Limits

    doc = {
        "mesh": SPHERE,
        "camera": {"eye": [0, 0.5, 3], "orbit": {"frames": 5}},
        "textures": {"grid": {"builtin": "uv-grid", "size": 16}},
        "layers": [
            {"effect": "sphere_map", "texture": "grid"},
            {"effect": "matrix", "texture": "grid", "scroll_per_s": [0.5, 0]},
        ],
        "output": {"width": 24, "height": 24, "formats": ["usdz"], "texcoords": "none"},
    }
    u, _, scene, _ = write(doc, tmp_path)
    attrs = [u.mesh.GetPointsAttr(), u.mesh.GetNormalsAttr()]
    attrs += [p.GetAttr() for p in u.primvars.GetAuthoredPrimvars()]
    held = sum(
        np.asarray(a.Get(t), dtype=np.float32).nbytes
        for a in attrs
        for t in [Usd.TimeCode.Default(), *a.GetTimeSamples()]
    )
    v = len(u.mesh.GetPointsAttr().Get())
    estimate = usd_bytes(v, list(scene.layers), 5, orbit=True)
    assert held <= estimate <= held + v * 2 * 4  # the matrix layer, on st, counted all the same
    check_export(scene, v, Limits(texcoords_bytes=estimate))
    with pytest.raises(SceneError) as caught:
        check_export(scene, v, Limits(texcoords_bytes=estimate - 1))
    assert caught.value.errors[0].pointer == "/output/formats"
