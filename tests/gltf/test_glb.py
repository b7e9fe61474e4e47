"""scene.glb read back (pygltflib): the exported coordinates exactly (in glTF orientation),
the texture transform's parameters, the fall-backs (shear, a model matrix glTF cannot hold, a
mesh without uvs, zero normals), the animations; every file passes the Khronos validator with
no error and no warning (DESIGN §15)."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from PIL import Image

from renderer import example_scenes, export
from renderer import transforms as tf
from renderer.effects.matrix import uv_matrix
from renderer.inputs import load_inputs
from schemas import SceneError
from schemas.layers import MatrixLayer
from schemas.scene import parse_scene
from tests.gltf.conftest import Validate, assert_valid, validate_many
from tests.gltf.read import Glb, gltf_matrix, to_gltf
from tests.gltf.scenes import MATRIX, SPHERE, spot_scene
from tests.scenes import LAYERS, full
from tests.unit.test_canonical import SMALL, scenes_from_schema

F32 = np.float32


def write(doc: dict[str, Any], tmp: Path, validate: Validate) -> tuple[Glb, Any, list[Any]]:
    """The glb of a scene (numpy only: no GL), validated; with the inputs and the export's
    float64 coordinates of every frame."""
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    env_at = inputs.env_at if scene.orbit() is not None else None
    coords = export.compute(list(scene.layers), inputs.env, scene.times(), "f64", env_at=env_at)
    path = tmp / "scene.glb"
    export.write_glb(path, scene, inputs, coords)
    assert_valid(validate(path))
    return Glb(path), inputs, coords


def test_every_layer_holds_the_exported_coordinates(
    assets: Path, tmp_path: Path, validate: Validate
) -> None:
    layers = [
        MATRIX,
        {"effect": "projector", "texture": "spot", "eye": [1, 2, 2], "target": [0, 0, 0]},
        SPHERE,
        {"effect": "matrix", "texture": "pisa", "source": "position_object", "scale": [2, 3]},
    ]
    g, inputs, coords = write({**spot_scene(assets, MATRIX), "layers": layers}, tmp_path, validate)
    mesh = inputs.mesh
    # the mesh as loaded, in the export's vertex order
    assert np.array_equal(g.attribute("POSITION"), mesh.positions.astype(F32))
    assert np.array_equal(g.attribute("TEXCOORD_0"), to_gltf(mesh.uvs).astype(F32))
    normals = g.attribute("NORMAL")
    assert np.allclose(normals, mesh.normals, atol=1e-6)
    assert np.array_equal(g.accessor(g.json["meshes"][0]["primitives"][0]["indices"]),
                          mesh.indices.reshape(-1))  # fmt: skip
    # the projector's raw (s, t, r, q); the sphere map baked; the position source baked
    assert np.array_equal(g.attribute("_TEXGEN_STRQ_1"), coords[1].coords[0].astype(F32))
    assert np.array_equal(g.attribute("TEXCOORD_1"), to_gltf(coords[2].coords[0]).astype(F32))
    described = g.texgen["layers"]
    assert [d["gltf"]["as"] for d in described] == [
        "baseColorTexture", "_TEXGEN_STRQ_1", "TEXCOORD_1", "TEXCOORD_2",
    ]  # fmt: skip
    # a layer outside the material: its transform applied to its set gives its coordinates
    k3 = described[3]["gltf"]
    uv3 = g.attribute(f"TEXCOORD_{k3['texCoord']}").astype(np.float64)
    got = np.column_stack([uv3, np.ones(len(uv3))]) @ gltf_matrix(k3["KHR_texture_transform"]).T
    assert np.abs(got[:, :2] - to_gltf(coords[3].coords[0])).max() < 1e-5
    # every layer described, with its texture in the file
    assert [d["effect"] for d in described] == ["matrix", "projector", "sphere_map", "matrix"]
    assert {g.json["images"][t["source"]]["name"] for t in g.json["textures"]} == {"spot", "pisa"}


def test_texture_transform_parameters(assets: Path, tmp_path: Path, validate: Validate) -> None:
    """KHR_texture_transform from F · A · F: for A = T(o) · R(θ) · S(s), offset
    (o_x − s_y sin θ, 1 − o_y − s_y cos θ), rotation θ, scale s (as Blender's exporter writes
    it); a viewer's T · R · S of them on TEXCOORD_0 gives the exported coordinates."""
    g, _inputs, coords = write(spot_scene(assets, MATRIX), tmp_path, validate)
    a = uv_matrix(MatrixLayer.model_validate_json(json.dumps(MATRIX)), 0.0)
    o, theta, s = tf.trs_of(a)  # type: ignore[misc]
    transform = g.base_texture["extensions"]["KHR_texture_transform"]
    assert transform["rotation"] == pytest.approx(theta) and theta == pytest.approx(
        math.radians(25)
    )
    assert transform["scale"] == pytest.approx([1.6, 0.7])
    expected = [o[0] - s[1] * math.sin(theta), 1 - o[1] - s[1] * math.cos(theta)]
    assert transform["offset"] == pytest.approx(expected, abs=1e-12)
    uv = g.attribute("TEXCOORD_0").astype(np.float64)
    got = np.column_stack([uv, np.ones(len(uv))]) @ gltf_matrix(transform).T
    assert np.abs(got[:, :2] - to_gltf(coords[0].coords[0])).max() < 1e-5
    assert "KHR_texture_transform" in g.json["extensionsUsed"]
    assert "KHR_materials_unlit" in g.json["materials"][0]["extensions"]
    assert g.texgen["exact_colour"] is True


def test_shear_falls_back_to_a_bake(assets: Path, tmp_path: Path, validate: Validate) -> None:
    """A matrix with shear (which T · R · S cannot hold) is baked into a uv set; its motion
    (a scroll) stays a transform on that set."""
    shear = {"effect": "matrix", "texture": "spot", "matrix": [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}
    g, _, coords = write(spot_scene(assets, shear), tmp_path, validate)
    info = g.base_texture
    assert info["texCoord"] == 1 and "extensions" not in info
    assert np.array_equal(g.attribute("TEXCOORD_1"), to_gltf(coords[0].coords[0]).astype(F32))
    assert "shear" in g.texgen["layers"][0]["gltf"]["note"]
    moving = {**shear, "scroll_per_s": [0.25, 0.0]}
    doc = spot_scene(assets, moving, frames={"times": [0.0, 0.5]})
    g, _, coords = write(doc, tmp_path, validate)
    transform = g.base_texture["extensions"]["KHR_texture_transform"]
    uv = g.attribute("TEXCOORD_1").astype(np.float64)
    got = np.column_stack([uv, np.ones(len(uv))]) @ gltf_matrix(transform).T
    assert np.abs(got[:, :2] - to_gltf(coords[0].coords[0])).max() < 1e-5
    (channel,) = g.json["animations"][0]["channels"]
    pointer = channel["target"]["extensions"]["KHR_animation_pointer"]["pointer"]
    assert pointer.endswith("/baseColorTexture/extensions/KHR_texture_transform/offset")


def test_animation_offsets_are_unwrapped(assets: Path, tmp_path: Path, validate: Validate) -> None:
    """Keys at the frame times; offsets that follow the scroll between keys (not wrapped back
    into [0, 1)), the first reduced; huge times stay small and exact."""
    scroll = {"effect": "matrix", "texture": "spot", "scroll_per_s": [0.75, 0.4]}
    times = [1e6, 1e6 + 0.5, 1e6 + 1.0, 1e6 + 1.5]
    g, _, _ = write(spot_scene(assets, scroll, frames={"times": times}), tmp_path, validate)
    (anim,) = g.json["animations"]
    (sampler,) = anim["samplers"]
    keys = g.accessor(sampler["input"])
    assert keys.tolist() == pytest.approx(times)
    offsets = g.accessor(sampler["output"]).astype(np.float64)
    assert np.allclose(np.diff(offsets, axis=0), [[0.375, -0.2]] * 3, atol=1e-5)
    first = g.base_texture["extensions"]["KHR_texture_transform"].get("offset", [0.0, 0.0])
    assert np.allclose(offsets[0], first, atol=1e-7)
    # GL's translation (here (o_x, −o_y): no rotation, unit scale), reduced like Texgen's
    assert 0 <= first[0] < 1 and 0 <= -first[1] < 1
    assert g.json["extensionsUsed"][-1] == "KHR_animation_pointer"


def test_negative_and_non_increasing_times(
    assets: Path, tmp_path: Path, validate: Validate
) -> None:
    scroll = {"effect": "matrix", "texture": "spot", "scroll_per_s": [0.5, 0.0]}
    g, _, _ = write(spot_scene(assets, scroll, frames={"times": [-1.0, 0.0]}), tmp_path, validate)
    keys = g.accessor(g.json["animations"][0]["samplers"][0]["input"])
    assert keys.tolist() == [0.0, 1.0]
    assert any("minus -1.0" in n for n in g.texgen["notes"])
    doc = spot_scene(assets, scroll, frames={"times": [1.0, 0.0]})
    g, _, _ = write(doc, tmp_path, validate)
    assert "animations" not in g.json or not g.json["animations"]
    assert any("do not increase" in n for n in g.texgen["notes"])


def test_camera_node_and_projector_nodes(assets: Path, tmp_path: Path, validate: Validate) -> None:
    ortho = {
        "effect": "projector", "texture": "pisa", "eye": [0, 3, 0.5], "target": [0, 0, 0],
        "projection": "orthographic", "height": 1.5,
    }  # fmt: skip
    g, inputs, _ = write(spot_scene(assets, ortho), tmp_path, validate)
    nodes = {n["name"]: n for n in g.json["nodes"]}
    cam = g.json["cameras"][nodes["camera"]["camera"]]
    assert cam["perspective"]["yfov"] == pytest.approx(math.radians(40))
    assert cam["perspective"]["aspectRatio"] == 1.0
    assert nodes["camera"]["translation"] == pytest.approx([1.6, 0.6, 1.9])
    world = _node_matrix(nodes["camera"])
    assert np.allclose(world, np.linalg.inv(inputs.env.view), atol=1e-9)
    proj = g.json["cameras"][nodes["layer0"]["camera"]]
    pisa = inputs.textures["pisa"]
    assert proj["orthographic"]["ymag"] == 0.75
    assert proj["orthographic"]["xmag"] == pytest.approx(0.75 * pisa.width / pisa.height)
    assert np.allclose(
        _node_matrix(nodes["layer0"]),
        np.linalg.inv(tf.look_at([0, 3, 0.5], [0, 0, 0], [0, 1, 0])),
    )
    mesh = nodes["mesh"]
    assert mesh["rotation"] == pytest.approx(
        [0, math.sin(math.radians(-10)), 0, math.cos(math.radians(10))]
    )
    assert g.texgen["nodes"][0]["projection"] == "orthographic"


def _node_matrix(node: dict[str, Any]) -> np.ndarray:
    from trimesh import transformations as tt

    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    m = tt.quaternion_matrix([w, x, y, z])
    m[:3, :3] *= np.asarray(node.get("scale", [1, 1, 1]))
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def test_matrix_camera(tmp_path: Path, validate: Validate) -> None:
    view = tf.look_at([0, 1, 3], [0, 0, 0], [0, 1, 0])
    proj = tf.perspective(50, 2.0, 0.5, 20)
    doc = {
        "mesh": {"builtin": "cube"},
        "camera": {"view": view.tolist(), "projection": proj.tolist()},
        "output": {"width": 64, "height": 32, "formats": ["glb"]},
    }
    g, _, _ = write(doc, tmp_path, validate)
    (cam,) = g.json["cameras"]
    p = cam["perspective"]
    assert p["yfov"] == pytest.approx(math.radians(50)) and p["aspectRatio"] == pytest.approx(2)
    assert p["znear"] == pytest.approx(0.5) and p["zfar"] == pytest.approx(20)
    off_centre = tf.frustum(-0.1, 0.3, -0.1, 0.1, 0.5, 20)
    doc["camera"] = {"view": view.tolist(), "projection": off_centre.tolist()}
    g, _, _ = write(doc, tmp_path, validate)
    assert not g.json.get("cameras")
    assert any("not a glTF camera" in n for n in g.texgen["notes"])
    # a view that flattens the world (singular) and a projection with an infinite far plane:
    # no camera node either, and the file is still written (not a crash, not a warning)
    flat = (tf.scale([1, 1, 0]) @ view).tolist()
    infinite = proj.copy()
    infinite[2, 2], infinite[2, 3] = -1.0, -1.0  # far → ∞ (near 0.5)
    for camera in ({"view": flat, "projection": proj.tolist()},
                   {"view": view.tolist(), "projection": infinite.tolist()}):  # fmt: skip
        doc["camera"] = camera
        g, _, _ = write(doc, tmp_path, validate)
        assert not g.json.get("cameras")
        assert any("not a glTF camera" in n for n in g.texgen["notes"])


def test_turntable_is_the_camera_node_animation(tmp_path: Path, validate: Validate) -> None:
    doc = {
        "mesh": {"builtin": "cube"},
        "camera": {"eye": [0, 1, 3], "orbit": {"frames": 4}},
        "output": {"width": 32, "height": 32, "formats": ["glb"]},
    }
    g, _, _ = write(doc, tmp_path, validate)
    (anim,) = g.json["animations"]
    assert anim["name"] == "turntable"
    paths = {c["target"]["path"]: c for c in anim["channels"]}
    translation = anim["samplers"][paths["translation"]["sampler"]]
    eyes = g.accessor(translation["output"])
    assert np.allclose(eyes, [[0, 1, 3], [3, 1, 0], [0, 1, -3], [-3, 1, 0]], atol=1e-5)
    keys = g.accessor(translation["input"])
    assert np.allclose(keys, np.arange(4) / 24.0)


def test_animations_share_their_key_times(assets: Path, tmp_path: Path, validate: Validate) -> None:
    """A turntable and a moving layer over the same frame times read one input accessor."""
    scroll = {"effect": "matrix", "texture": "spot", "scroll_per_s": [0.5, 0.0]}
    doc = spot_scene(assets, scroll, frames={"times": [0.0, 0.25, 0.5]})
    doc["camera"] = {**doc["camera"], "orbit": {"frames": 3}}
    g, _, _ = write(doc, tmp_path, validate)
    inputs = {s["input"] for a in g.json["animations"] for s in a["samplers"]}
    assert len(g.json["animations"]) == 2 and len(inputs) == 1
    assert g.accessor(inputs.pop()).tolist() == [0.0, 0.25, 0.5]


def test_mesh_without_uvs_and_zero_normals(tmp_path: Path, validate: Validate) -> None:
    """A baked set is TEXCOORD_0 when the mesh has no uvs (sets stay contiguous); a vertex
    without a normal gets a unit one in the file, and the note says how many."""
    doc = {
        "mesh": {
            "positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 2, 2]],
            "indices": [[0, 1, 2], [3, 3, 3]],
        },
        "textures": {"c": {"builtin": "checker", "size": 16}},
        "layers": [{"effect": "sphere_map", "texture": "c", "combine": "replace"}],
        "output": {"width": 32, "height": 32, "formats": ["glb"]},
    }
    g, _, coords = write(doc, tmp_path, validate)
    assert "TEXCOORD_1" not in g.attributes
    assert np.array_equal(g.attribute("TEXCOORD_0"), to_gltf(coords[0].coords[0]).astype(F32))
    assert g.base_texture.get("texCoord", 0) == 0
    normals = g.attribute("NORMAL")
    assert np.allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-6)
    assert any("1 vertices have no normal" in n for n in g.texgen["notes"])


def test_model_matrix_glTF_cannot_hold_is_baked(tmp_path: Path, validate: Validate) -> None:
    shear = [[1, 0.4, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    doc = {
        "mesh": {"builtin": "cube"},
        "model": shear,
        "output": {"width": 32, "height": 32, "formats": ["glb"]},
    }
    g, inputs, _ = write(doc, tmp_path, validate)
    nodes = {n["name"]: n for n in g.json["nodes"]}
    assert not {"matrix", "translation", "rotation", "scale"} & set(nodes["mesh"])
    p = inputs.mesh.positions
    expected = p @ np.array(shear)[:3, :3].T + [0.5, 0, 0]
    assert np.allclose(g.attribute("POSITION"), expected, atol=1e-6)
    assert any("shear" in n for n in g.texgen["notes"])
    mirrored = {**doc, "model": {"scale": [-1, 2, 1]}}
    g, _, _ = write(mirrored, tmp_path, validate)
    mesh = {n["name"]: n for n in g.json["nodes"]}["mesh"]
    assert np.allclose(_node_matrix(mesh)[:3, :3], np.diag([-1, 2, 1]))


@pytest.mark.parametrize("name", example_scenes.names())
def test_examples_with_glb(name: str, tmp_path: Path, validate: Validate) -> None:
    """Each built-in example (``texgen example NAME``) with glb among its formats."""
    doc = json.loads(example_scenes.text(name))
    doc["output"] = {**doc.get("output", {}), "formats": ["png", "glb"]}
    g, _, _ = write(doc, tmp_path, validate)
    assert len(g.texgen["layers"]) == len(doc["layers"])


@pytest.mark.parametrize("effect", sorted(LAYERS))
def test_full_option_scenes(effect: str, tmp_path: Path, validate: Validate) -> None:
    """Every optional field given (tests/scenes.py, as the back-ends' every-option runs)."""
    g, _, _ = write(full(effect), tmp_path, validate)
    assert g.texgen["layers"][0]["effect"] == full(effect)["layers"][0]["effect"]


ENOUGH = 40  # valid scenes written and validated, at most


def test_scenes_drawn_from_the_schema(tmp_path: Path, validate: Validate) -> None:
    """Any valid scene gives a valid glb: scenes drawn from the JSON Schema (odd matrices,
    cameras, projectors, times; numbers within ±1e30, so that the float64 export itself
    stays finite), each glb written (numpy only), then all validated at once; a number glTF's
    float32 cannot hold is a clear error naming its field."""
    paths: list[Path] = []
    refused: list[str] = []

    @settings(
        max_examples=500, deadline=None, database=None, suppress_health_check=list(HealthCheck)
    )
    @given(scenes_from_schema(bound=1e30))
    def draw(doc: Any) -> None:
        if len(paths) >= ENOUGH:
            return  # bounded: the draws are valid often now (names follow propertyNames)
        mesh = doc.get("mesh") if isinstance(doc, dict) else None
        if isinstance(mesh, dict) and mesh.get("uvs") == "generate":
            del mesh["uvs"]  # no xatlas unwrap per draw (tests/render/test_bake unwraps)
        try:
            scene = parse_scene(doc, SMALL)
            inputs = load_inputs(scene, SMALL)
        except SceneError:
            return  # not a valid scene, or bytes that do not decode: not this property
        env_at = inputs.env_at if scene.orbit() is not None else None
        times = scene.times()
        coords = export.compute(list(scene.layers), inputs.env, times, "f64", env_at=env_at)
        path = tmp_path / f"{len(paths)}.glb"
        try:
            export.write_glb(path, scene, inputs, coords)
        except SceneError as exc:  # glTF holds float32: a clear error naming the field
            assert all(e.pointer and "float32" in e.message for e in exc.errors), exc
            refused.append(exc.errors[0].pointer)
            return
        paths.append(path)

    draw()
    assert len(paths) >= 8, f"only {len(paths)} valid scenes written ({len(refused)} refused)"
    for report in validate_many(paths):
        assert_valid(report)


@pytest.mark.parametrize(
    ("change", "pointer"),
    [
        ({"model": {"translate": [4e38, 0, 0]}}, "/model"),
        ({"camera": {"eye": [0, 0, 1e39], "target": [0, 0, 0]}}, "/camera"),
    ],
)
def test_beyond_float32_is_an_error_naming_the_field(
    change: dict[str, Any], pointer: str, tmp_path: Path
) -> None:
    """glTF stores float32: a pose beyond it is refused by its JSON pointer, never a NaN in the
    file or an exception without one."""
    doc = {"mesh": {"builtin": "cube"}, "output": {"formats": ["glb"]}, **change}
    scene = parse_scene(doc)
    inputs = load_inputs(scene)
    coords = export.compute(list(scene.layers), inputs.env, scene.times(), "f64")
    with pytest.raises(SceneError) as caught:
        export.write_glb(tmp_path / "scene.glb", scene, inputs, coords)
    assert caught.value.errors[0].pointer == pointer
    assert "float32" in caught.value.errors[0].message


def test_texgen_render_of_the_matrix_example_with_glb(tmp_path: Path, validate: Validate) -> None:
    """DESIGN §15's "done when", as a user types it: ``texgen example matrix`` with
    ``"formats": ["png", "glb"]`` through ``texgen render`` gives a valid glb whose scroll is a
    KHR_animation_pointer animation over the frame times."""
    from tests.unit.test_cli import texgen

    doc = json.loads(texgen("example", "matrix").stdout)
    doc["output"] = {**doc["output"], "width": 32, "height": 32, "formats": ["png", "glb"]}
    (tmp_path / "scene.json").write_text(json.dumps(doc))
    out = texgen("render", str(tmp_path / "scene.json"), "-o", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    path = tmp_path / "out" / "scene.glb"
    assert_valid(validate(path))
    g = Glb(path)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert "scene.glb" in report["files"] and report["timings_ms"]["glb"] > 0
    (anim,) = g.json["animations"]
    pointers = {
        c["target"]["extensions"]["KHR_animation_pointer"]["pointer"].rsplit("/", 1)[1]
        for c in anim["channels"]
    }
    assert pointers == {"offset", "rotation"}  # the scroll, and the spin about the centre
    keys = g.accessor(anim["samplers"][0]["input"])
    assert np.allclose(keys, np.arange(8) / 8)


def test_a_glb_only_job_draws_no_frames(assets: Path, tmp_path: Path, validate: Validate) -> None:
    """Only what the scene calls for: formats ["glb"] writes scene.glb and the report — its QA
    from frame 0's mask — and draws none of its frames."""
    from renderer.render import render_scene

    doc = spot_scene(assets, SCROLL_LAYER, frames={"count": 6, "fps": 6})
    doc["output"] = {**doc["output"], "formats": ["glb"]}
    report = render_scene(parse_scene(doc), tmp_path)
    files = {p.name for p in tmp_path.iterdir()}
    assert files == {"scene.glb", "report.json"}
    assert report["frames"] == {"requested": 6, "rendered": 0, "reused": 6}
    assert report["timings_ms"].get("render", 0) == 0
    assert report["layers"][0]["coverage_pct"] > 0  # the QA mask was drawn
    assert_valid(validate(tmp_path / "scene.glb"))
    assert len(Glb(tmp_path / "scene.glb").json["animations"]) == 1


SCROLL_LAYER = {"effect": "matrix", "texture": "spot", "scroll_per_s": [0.5, 0.0]}


def test_environment_layers_travel_as_directions(tmp_path: Path, validate: Validate) -> None:
    """An environment layer is its d_env per vertex (``_TEXGEN_DIR_i``, the export's
    directions as float32); a cube map is embedded as one 6n × n strip of its faces; an
    equirect map's sampler repeats along s and clamps along t."""
    doc = {
        "mesh": {"builtin": "torus", "subdivisions": 6},
        "textures": {
            "grid": {"builtin": "uv-grid", "size": 32},
            "env": {"convert": "grid", "from": "equirect", "to": "cube", "size": 16},
        },
        "layers": [
            {"effect": "environment", "texture": "env", "mapping": "cube"},
            {"effect": "environment", "texture": "grid", "vector": "normal", "combine": "add"},
        ],
    }
    g, _, coords = write(doc, tmp_path, validate)
    for i in (0, 1):
        got = g.attribute(f"_TEXGEN_DIR_{i}")
        assert np.array_equal(got, coords[i].coords[0][:, :3].astype(F32))
    strip = next(im for im in g.json["images"] if im["name"] == "env")
    view = g.json["bufferViews"][strip["bufferView"]]
    start = view.get("byteOffset", 0)
    img = Image.open(io.BytesIO(g.blob[start : start + view["byteLength"]]))
    assert img.size == (6 * 16, 16)
    grid_tex = next(t for t in g.json["textures"] if t["name"] == "grid")
    sampler = g.json["samplers"][grid_tex["sampler"]]
    assert (sampler["wrapS"], sampler["wrapT"]) == (10497, 33071)  # REPEAT, CLAMP_TO_EDGE
    notes = json.dumps(g.json["extras"], ensure_ascii=False)
    assert "6n × n strip" in notes
