"""Environment maps as files, for ``texgen convert``: one image per map, or six for a cube
(a path holding ``{face}``, expanded to px, nx, py, ny, pz, nz). 8-bit and 16-bit images are
sRGB unless ``linear``; EXR is linear and written as half floats (float with ``--float``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from renderer import envmaps
from renderer.encode import write_exr, write_png
from renderer.textures import cube_from_faces, decode_image
from schemas import DEFAULT_LIMITS, SceneError
from schemas.texture import FACES, layout_shape

F64 = NDArray[np.float64]


def face_paths(path: str, layout: str) -> list[Path]:
    """The files a map of ``layout`` is read from or written to."""
    if layout != "cube":
        return [Path(path)]
    if "{face}" not in path:
        raise SceneError.at(
            "", f"a cube map's path must hold {{face}}, as in sky_{{face}}.png: {path}"
        )
    return [Path(path.replace("{face}", f)) for f in FACES]


def read_map(path: str, layout: str, *, linear: bool = False) -> F64:
    """Linear float64 texels in ``renderer.envmaps``' layout (bottom row first; a cube's
    faces with each image's top row first)."""
    images = []
    for p in face_paths(path, layout):
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise SceneError.at("", f"cannot read {p}: {exc.strerror}") from None
        images.append(decode_image(data, str(p), DEFAULT_LIMITS, linear=linear))
    tex = cube_from_faces(images, path) if layout == "cube" else images[0]
    return np.asarray(tex.pixels, dtype=np.float64)


def default_size(pixels: F64, dst: str) -> int:
    """The size that keeps about the source's texel count."""
    texels = int(np.prod(pixels.shape[:-1]))
    per_size = math.prod(layout_shape(dst, 1))  # texels per size²
    return max(2, round(math.sqrt(texels / per_size)))


def write_map(
    path: str, layout: str, pixels: NDArray[np.floating], *, float32: bool = False
) -> list[Path]:
    """Write a map (PNG: 8-bit sRGB; EXR: linear) and return the files written."""
    paths = face_paths(path, layout)
    images = list(pixels) if layout == "cube" else [pixels[::-1]]  # files: top row first
    for p, img in zip(paths, images, strict=True):
        frame = np.ascontiguousarray(img, dtype=np.float32)
        if p.suffix.lower() == ".exr":
            write_exr(p, frame, pixel_type="float" if float32 else "half")
        elif p.suffix.lower() == ".png":
            write_png(p, frame)
        else:
            raise SceneError.at("", f"{p}: the output must be .png or .exr")
    return paths


def convert_file(
    src_path: str,
    dst_path: str,
    src: str,
    dst: str,
    *,
    size: int | None = None,
    linear: bool = False,
    float32: bool = False,
) -> list[Path]:
    pixels = read_map(src_path, src, linear=linear)
    n = size or default_size(pixels, dst)
    if layout_shape(dst, n)[2] > DEFAULT_LIMITS.texture_side:
        raise SceneError.at("", f"--size {n} makes a map wider than {DEFAULT_LIMITS.texture_side}")
    out = envmaps.convert(pixels, src, dst, n)
    return write_map(dst_path, dst, out, float32=float32)
