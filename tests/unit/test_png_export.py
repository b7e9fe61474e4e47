"""The faster frame and export paths give the same results: fpng PNGs decode (libpng through
OIIO, and Pillow) to the pixels OIIO's writer gives; npz coordinates are the same arrays
compressed or not."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from PIL import Image

from renderer import encode
from renderer.render import texcoords_only
from schemas import parse_scene


def frame(partial_alpha: bool) -> np.ndarray:
    rng = np.random.default_rng(3)
    f = rng.random((48, 64, 4)).astype(np.float32)
    f[..., 3] = rng.random((48, 64)) if partial_alpha else (f[..., 3] > 0.3)
    return f


def decoded(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The file's 8-bit pixels as Pillow and as libpng (OIIO, asked for raw values) read
    them."""
    with Image.open(path) as im:
        pil = np.asarray(im)
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    assert inp is not None, oiio.geterror()
    try:
        raw = np.asarray(inp.read_image(0, 0, 0, 4, "uint8"))
    finally:
        inp.close()
    return pil, raw


def test_fpng_frame_decodes_to_the_formula_and_to_oiios_pixels(tmp_path: Path) -> None:
    f = frame(partial_alpha=False)
    want = encode.to_png8_pixels(f)
    fast, slow = tmp_path / "fast.png", tmp_path / "slow.png"
    encode.write_png(fast, f, bits=8, compression=encode.FPNG_LEVEL)
    encode.write_png(slow, f, bits=8, compression=6)
    assert fast.read_bytes() != slow.read_bytes()  # another encoder wrote it
    with Image.open(fast) as im:
        im.verify()
    for got in (*decoded(fast), *decoded(slow)):
        np.testing.assert_array_equal(got, want)


def test_partial_alpha_is_stored_as_oiio_stores_it(tmp_path: Path) -> None:
    """OIIO de-associates partial alpha when it writes a PNG; the fpng path does the same
    first, so both files decode to the same pixels — for every (code, alpha) pair."""
    code, alpha = np.meshgrid(np.arange(256), np.arange(256))
    pixels = np.stack([code, 255 - code, code // 2, alpha], axis=-1).astype(np.uint8)
    ref = tmp_path / "oiio.png"
    encode.write_png_oiio(ref, pixels.copy(), 6)
    fast = tmp_path / "fast.png"
    fast.write_bytes(encode._fpng().from_ndarray(encode.deassociate_like_oiio(pixels.copy())))
    for a, b in zip(decoded(ref), decoded(fast), strict=True):
        np.testing.assert_array_equal(a, b)
    f = frame(partial_alpha=True)  # and through write_png itself
    one, six = tmp_path / "one.png", tmp_path / "six.png"
    encode.write_png(one, f, bits=8, compression=encode.FPNG_LEVEL)
    encode.write_png(six, f, bits=8, compression=6)
    assert one.read_bytes() != six.read_bytes()
    for a, b in zip(decoded(one), decoded(six), strict=True):
        np.testing.assert_array_equal(a, b)


def test_without_fpng_every_level_goes_through_oiio(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    f = frame(partial_alpha=False)
    monkeypatch.setattr(encode, "_fpng", lambda: None)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    encode.write_png(a, f, bits=8, compression=1)
    encode.write_png_oiio(b, encode.to_png8_pixels(f), 1)
    assert a.read_bytes() == b.read_bytes()
    c = tmp_path / "c.png"
    encode.write_png(c, f, bits=16, compression=1)  # 16-bit: OIIO
    inp = oiio.ImageInput.open(str(c))
    assert inp is not None and inp.spec().format == oiio.UINT16
    inp.close()


SCENE = {
    "mesh": {"builtin": "sphere", "subdivisions": 3},
    "textures": {"t": {"builtin": "checker", "size": 8}},
    "layers": [
        {"effect": "matrix", "texture": "t", "scroll_per_s": [0.1, 0]},
        {"effect": "projector", "texture": "t", "eye": [2, 2, 2], "target": [0, 0, 0]},
        {"effect": "sphere_map", "texture": "t"},
    ],
    "frames": {"times": [0.0, 0.25]},
}


def test_npz_is_stored_uncompressed_unless_asked(tmp_path: Path) -> None:
    plain, packed = tmp_path / "plain.npz", tmp_path / "packed.npz"
    texcoords_only(parse_scene(SCENE), plain)
    texcoords_only(parse_scene({**SCENE, "output": {"npz_compression": True}}), packed)
    kinds = {i.compress_type for i in zipfile.ZipFile(plain).infolist()}
    assert kinds == {zipfile.ZIP_STORED}
    assert {i.compress_type for i in zipfile.ZipFile(packed).infolist()} == {zipfile.ZIP_DEFLATED}
    a, b = np.load(plain), np.load(packed)
    assert sorted(a.files) == sorted(b.files)
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k])
    # an animated layer has a slice per time, a static one a single slice, equal to frame 0
    assert a["layer0"].shape[0] == 2 and a["layer1"].shape[0] == 1
    static = np.load(plain)["layer1"][0]
    one = tmp_path / "one.npz"
    texcoords_only(parse_scene({**SCENE, "frames": {"times": [0.0]}}), one)
    np.testing.assert_array_equal(np.load(one)["layer1"][0], static)
    np.testing.assert_array_equal(np.load(one)["layer0"][0], a["layer0"][0])


def test_streamed_json_is_the_text_of_the_whole_document(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """texcoords.json goes out in chunks of rows; the text is the one json.dump of the whole
    document gives, at any chunk size (7 rows here, so chunks and frames both split)."""
    import json

    from renderer import export
    from renderer.export import json as export_json
    from renderer.inputs import load_inputs

    scene = parse_scene(SCENE)
    inputs = load_inputs(scene)
    coords = export.compute(list(scene.layers), inputs.env, scene.times(), "f64")
    document = {  # DESIGN §4, built whole: what the stream must equal
        "positions": np.asarray(inputs.mesh.positions, dtype=np.float64).tolist(),
        "times": [float(t) for t in scene.times()],
        "layers": [
            {
                "index": lc.index,
                "effect": lc.effect,
                "components": list(lc.components),
                "coords": lc.coords.tolist(),
                "valid": lc.valid.tolist(),
            }
            for lc in coords
        ],
    }
    whole = json.dumps(document, separators=(",", ":"))
    for rows in (7, export_json.ROWS_PER_CHUNK):
        monkeypatch.setattr(export_json, "ROWS_PER_CHUNK", rows)
        path = tmp_path / f"c{rows}.json"
        export.write_json(path, inputs.mesh.positions, scene.times(), coords)
        assert path.read_text() == whole


DATA = Path(__file__).with_name("data")


def test_export_is_bit_equal_to_the_export_before_the_speed_work(tmp_path: Path) -> None:
    """``data/export_f10a591.npz`` was written by the code at f10a591, before the export was
    made faster (compressed then): every array of the same scene — two matrix layers (one
    animated, one on eye normals, mirrored), a perspective and an orthographic projector, both
    sphere-map modes, times up to 1e6 s — agrees now to 4 ulp (bit-equal on the machine that
    wrote it; not on every other: numpy's float64 sin/cos take a CPU's own SIMD path, SVML on
    AVX-512, so one machine's float bits are no byte-exact reference for
    another's (the lesson of ``test_builtin_meshes_keep_their_bytes``)."""
    from schemas import parse_scene_json

    scene = parse_scene_json((DATA / "export_scene.json").read_text())
    out = tmp_path / "now.npz"
    texcoords_only(scene, out)
    old, now = np.load(DATA / "export_f10a591.npz"), np.load(out)
    assert sorted(old.files) == sorted(now.files)
    for k in old.files:
        assert old[k].dtype == now[k].dtype and old[k].shape == now[k].shape, k
        if np.issubdtype(old[k].dtype, np.floating):
            assert np.array_equal(np.isnan(now[k]), np.isnan(old[k])), k
            finite = ~np.isnan(old[k])
            np.testing.assert_array_max_ulp(now[k][finite], old[k][finite], maxulp=4)
        else:
            np.testing.assert_array_equal(now[k], old[k], err_msg=k)
