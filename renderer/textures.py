"""Textures as linear float RGBA arrays, bottom row first (GL's and texture space's order).

8-bit and 16-bit images are sRGB-encoded unless marked ``linear``; EXR is linear. Alpha is
straight. Decoding goes through OpenImageIO; an image's size is read from its header and
checked against the limits before its pixels are decoded.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from renderer.assets import AssetLookup, no_assets
from renderer.cache import LRU, spec_key
from renderer.envmaps import convert
from schemas import Limits, SceneError
from schemas.errors import escape
from schemas.texture import (
    FACES,
    AssetTexture,
    BuiltinTexture,
    Convert,
    CubeFaces,
    DataTexture,
    SphereMapFrom,
)
from schemas.texture import Texture as TextureSpec

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

MAGIC = {b"\x89PNG": "png", b"\xff\xd8\xff": "jpg", b"\x76\x2f\x31\x01": "exr"}


@dataclass(frozen=True)
class Texture:
    """Linear RGBA, (h, w, 4) float32, row 0 = t = 0 (the bottom of the image); a cube map
    (6, n, n, 4), faces +X, −X, +Y, −Y, +Z, −Z, row 0 = t = 0 (each face image's top row)."""

    pixels: F32
    digest: str = field(default="")

    @property
    def width(self) -> int:
        return int(self.pixels.shape[-2])

    @property
    def height(self) -> int:
        return int(self.pixels.shape[-3])

    @property
    def cube(self) -> bool:
        return self.pixels.ndim == 4

    @staticmethod
    def of(pixels: NDArray[np.floating]) -> Texture:
        px = np.ascontiguousarray(pixels, dtype=np.float32)
        return Texture(px, hashlib.sha256(px.tobytes()).hexdigest()[:32])


def srgb_to_linear(c: NDArray[np.floating]) -> NDArray[np.floating]:
    c = np.clip(c, 0.0, 1.0)
    out: NDArray[np.floating] = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return out


def linear_to_srgb(c: NDArray[np.floating]) -> NDArray[np.floating]:
    c = np.clip(c, 0.0, 1.0)
    out: NDArray[np.floating] = np.where(
        c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055
    )
    return out


def srgb_levels_to_linear(c: F64, steps: int) -> F64:
    """``srgb_to_linear(c)`` for values decoded from ``steps + 1`` integer codes (an 8-bit
    image: 255), bit for bit, through a table of the codes' values: the formula runs on 256
    values, not on every texel (a 1024² texture: 0.35 s → 0.03 s). Where a value is not one
    of the codes' (as float32, as OpenImageIO decodes them), the formula runs on every texel."""
    code = np.rint(np.clip(c, 0.0, 1.0) * steps).astype(np.intp)
    ramp = np.arange(steps + 1, dtype=np.float32)
    for levels in (ramp * (np.float32(1) / np.float32(steps)), ramp / np.float32(steps)):
        as_f64 = np.asarray(levels, np.float64)  # OIIO multiplies by 1/255 in float32
        if np.array_equal(as_f64[code], c):
            return np.asarray(srgb_to_linear(as_f64)[code])
    return np.asarray(srgb_to_linear(c))


def _display_to_linear(rgba: F64, linear: bool, steps: int | None = None) -> F64:
    """Colour to linear light unless ``linear``; ``steps``: the source's integer codes."""
    out = rgba.copy()
    if not linear:
        if steps is None:
            out[..., :3] = srgb_to_linear(out[..., :3])
        else:
            out[..., :3] = srgb_levels_to_linear(out[..., :3], steps)
    return out


def builtin_texture(spec: BuiltinTexture) -> Texture:
    n = spec.size
    c = (np.arange(n) + 0.5) / n
    s, t = np.meshgrid(c, c)  # row = t (bottom first), column = s
    rgba = np.ones((n, n, 4))
    if spec.builtin == "checker":
        on = ((np.floor(s * 8) + np.floor(t * 8)) % 2).astype(bool)
        rgba[..., :3] = np.where(on[..., None], 0.9, 0.1)
    elif spec.builtin == "uv-grid":
        rgba[..., 0], rgba[..., 1], rgba[..., 2] = s, t, 0.25
        line = (np.abs(s * 8 - np.round(s * 8)) < 0.04) | (np.abs(t * 8 - np.round(t * 8)) < 0.04)
        rgba[line, :3] = 1.0
        marker = (s < 0.25) & (t > 0.75)  # a white block top-left: shows orientation
        rgba[marker, :3] = 1.0
    else:  # spot: a soft-edged disc
        r = np.hypot(s - 0.5, t - 0.5)
        a = np.clip((0.45 - r) / 0.1, 0.0, 1.0)
        a = a * a * (3 - 2 * a)
        rgba[..., :3] = a[..., None]
        rgba[..., 3] = a
    return Texture.of(_display_to_linear(rgba, spec.linear))


def _sniff(data: bytes) -> str | None:
    for magic, kind in MAGIC.items():
        if data.startswith(magic):
            return kind
    return None


def decode_image(data: bytes, pointer: str, limits: Limits, *, linear: bool) -> Texture:
    """Decode PNG/JPEG/EXR bytes with OpenImageIO, checking the header's size first."""
    import OpenImageIO as oiio

    kind = _sniff(data)
    if kind is None:
        raise SceneError.at(pointer, "is not a PNG, JPEG or EXR image")
    fd, path = tempfile.mkstemp(suffix="." + kind)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        inp = oiio.ImageInput.open(path)
        if inp is None:
            raise SceneError.at(pointer, f"could not be read as {kind}: {oiio.geterror()}")
        try:
            spec = inp.spec()
            w, h, ch = spec.width, spec.height, spec.nchannels
            if w <= 0 or h <= 0 or ch <= 0:
                raise SceneError.at(pointer, f"has an invalid size {w}×{h}×{ch}")
            side = limits.texture_side
            if w > side or h > side or w * h > limits.texture_pixels:
                raise SceneError.at(
                    pointer,
                    f"{w}×{h} exceeds the texture limit "
                    f"({side}×{side}, {limits.texture_pixels} pixels)",
                )
            is_float = spec.format.basetype in (oiio.HALF, oiio.FLOAT, oiio.DOUBLE)
            steps = {oiio.UINT8: 255, oiio.UINT16: 65535}.get(spec.format.basetype)
            px = inp.read_image(0, 0, 0, ch, "float")
            err = inp.geterror()
        finally:
            inp.close()
    finally:
        os.unlink(path)
    if px is None or err or np.shape(px) != (h, w, ch):
        raise SceneError.at(pointer, f"could not be decoded as {kind}: {err or 'truncated'}")
    px = np.asarray(px, dtype=np.float64)
    if not np.isfinite(px).all():
        raise SceneError.at(pointer, "holds NaN or Inf pixels")
    rgba = np.ones((h, w, 4))
    if ch < 3:
        rgba[..., :3] = px[..., :1]
        if ch == 2:
            rgba[..., 3] = px[..., 1]
    else:
        rgba[..., :3] = px[..., :3]
        if ch >= 4:
            rgba[..., 3] = px[..., 3]
    if not is_float:
        rgba = _display_to_linear(rgba, linear, steps)
    return Texture.of(rgba[::-1])


TEXTURE_CACHE: LRU[Texture] = LRU(512 * 1024 * 1024, lambda t: t.pixels.nbytes)


def load_texture(
    spec: BuiltinTexture | DataTexture | AssetTexture | SphereMapFrom,
    pointer: str,
    limits: Limits,
    assets: AssetLookup = no_assets,
) -> Texture:
    """Decode (or take from this process's cache) the texture a scene names."""

    def make() -> Texture:
        if isinstance(spec, BuiltinTexture):
            return builtin_texture(spec)
        if isinstance(spec, DataTexture):
            return decode_image(spec.payload(), pointer + "/data", limits, linear=spec.linear)
        if isinstance(spec, AssetTexture):
            try:
                found = assets(spec.asset)
            except KeyError:
                raise SceneError.at(pointer + "/asset", f"no asset {spec.asset}") from None
            return decode_image(found.data, pointer + "/asset", limits, linear=spec.linear)
        pano = load_texture(spec.sphere_map_from, pointer + "/sphere_map_from", limits, assets)
        return Texture.of(convert(pano.pixels.astype(np.float64), "equirect", "sphere", spec.size))

    tex = TEXTURE_CACHE.get_or_make(spec_key(spec), lambda: _frozen(make()))
    if tex.width > limits.texture_side or tex.height > limits.texture_side:
        raise SceneError.at(pointer, "the texture exceeds the size limit")
    return tex


def cube_from_faces(faces: list[Texture], pointer: str) -> Texture:
    """A cube map from six square face images of one size (each image's top row first)."""
    n = faces[0].width
    for name, face in zip(FACES, faces, strict=True):
        if face.width != face.height or face.width != n:
            raise SceneError.at(
                f"{pointer}/cube_faces/{name}",
                f"is {face.width}×{face.height}; cube faces are square and of one size"
                f" ({n}×{n}, the first face's)",
            )
    # images are stored bottom row first; a cube face's t = 0 is its image's top row
    return Texture.of(np.stack([f.pixels[::-1] for f in faces]))


def load_textures(
    specs: dict[str, TextureSpec],
    names: set[str],
    limits: Limits,
    assets: AssetLookup = no_assets,
) -> dict[str, Texture]:
    """The textures ``names`` of a scene's ``specs``, with the images a cube map or a
    conversion names loaded for it (each once)."""
    done: dict[str, Texture] = {}

    def get(name: str) -> Texture:
        if name in done:
            return done[name]
        spec, ptr = specs[name], f"/textures/{escape(name)}"
        if isinstance(spec, CubeFaces):
            faces = [get(ref) for ref in spec.cube_faces.names()]
            key = "|".join(("cube_faces", *(f.digest for f in faces)))
            tex = TEXTURE_CACHE.get_or_make(key, lambda: _frozen(cube_from_faces(faces, ptr)))
        elif isinstance(spec, Convert):
            src = get(spec.convert)
            key = f"convert|{src.digest}|{spec.from_}|{spec.to}|{spec.size}"

            def make() -> Texture:
                out = convert(src.pixels.astype(np.float64), spec.from_, spec.to, spec.size)
                return _frozen(Texture.of(out))

            tex = TEXTURE_CACHE.get_or_make(key, make)
        else:
            tex = load_texture(spec, ptr, limits, assets)
        done[name] = tex
        return tex

    return {name: get(name) for name in sorted(names)}


def _frozen(tex: Texture) -> Texture:
    tex.pixels.flags.writeable = False
    return tex
