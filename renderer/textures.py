"""Textures as linear float RGBA arrays, bottom row first (GL's and texture space's order).

8-bit and 16-bit images are sRGB-encoded unless marked ``linear``; EXR is linear. Alpha is
straight. Decoding goes through OpenImageIO; an image's size is read from its header and
checked against the limits before its pixels are decoded.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from renderer.assets import AssetLookup, no_assets
from renderer.cache import LRU, spec_key
from schemas import Limits, SceneError
from schemas.texture import AssetTexture, BuiltinTexture, DataTexture, SphereMapFrom

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

MAGIC = {b"\x89PNG": "png", b"\xff\xd8\xff": "jpg", b"\x76\x2f\x31\x01": "exr"}


@dataclass(frozen=True)
class Texture:
    """Linear RGBA, (h, w, 4) float32, row 0 = t = 0 (the bottom of the image)."""

    pixels: F32
    digest: str = field(default="")

    @property
    def width(self) -> int:
        return int(self.pixels.shape[1])

    @property
    def height(self) -> int:
        return int(self.pixels.shape[0])

    @staticmethod
    def of(pixels: NDArray[np.floating]) -> Texture:
        px = np.ascontiguousarray(pixels, dtype=np.float32)
        return Texture(px, hashlib.sha256(px.tobytes()).hexdigest()[:32])


def srgb_to_linear(c: NDArray[np.floating]) -> NDArray[np.floating]:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: NDArray[np.floating]) -> NDArray[np.floating]:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def _display_to_linear(rgba: F64, linear: bool) -> F64:
    out = rgba.copy()
    if not linear:
        out[..., :3] = srgb_to_linear(out[..., :3])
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
        rgba = _display_to_linear(rgba, linear)
    return Texture.of(rgba[::-1])


def sample_bilinear(img: F64, u: F64, v: F64, *, wrap_u: bool) -> F64:
    """Bilinear lookup at texture coordinates (u, v) in [0, 1] (texel centres at
    (i + 0.5) / n), wrapping u or clamping it, clamping v."""
    h, w = img.shape[:2]
    x = u * w - 0.5
    y = np.clip(v * h - 0.5, 0, h - 1)
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    x0i, y0i = x0.astype(np.int64), y0.astype(np.int64)
    x1i, y1i = x0i + 1, np.minimum(y0i + 1, h - 1)
    if wrap_u:
        x0i, x1i = x0i % w, x1i % w
    else:
        x0i, x1i = np.clip(x0i, 0, w - 1), np.clip(x1i, 0, w - 1)
    top = img[y1i, x0i] * (1 - fx) + img[y1i, x1i] * fx
    bottom = img[y0i, x0i] * (1 - fx) + img[y0i, x1i] * fx
    return np.asarray(bottom * (1 - fy) + top * fy)


def direction_to_equirect(d: F64) -> tuple[F64, F64]:
    """Equirectangular (u, v) of unit directions: u = 0.5 + atan2(x, −z) / 2π (−Z at the
    centre), v = 0.5 + asin(y) / π (up is v = 1)."""
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi)
    v = 0.5 + np.arcsin(np.clip(d[..., 1], -1.0, 1.0)) / math.pi
    return u, v


def sphere_map_directions(size: int) -> tuple[F64, NDArray[np.bool_]]:
    """For each texel of a sphere map, the reflected direction it stands for (GL_SPHERE_MAP
    inverted, viewer looking down −Z): with (x, y) = 2(s, t) − 1 and the sphere normal
    n = (x, y, sqrt(1 − x² − y²)), r = (0, 0, −1) − 2n(n · (0, 0, −1)) = (2xn_z, 2yn_z,
    2n_z² − 1). Texels outside the disc take the rim's direction, (0, 0, −1) excluded."""
    c = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = np.meshgrid(c, c)
    rr = x * x + y * y
    inside = rr <= 1.0
    scale = np.where(inside, 1.0, 1.0 / np.sqrt(np.maximum(rr, 1e-300)))
    x, y = x * scale, y * scale
    nz = np.sqrt(np.clip(1.0 - x * x - y * y, 0.0, 1.0))
    r = np.stack([2 * x * nz, 2 * y * nz, 2 * nz * nz - 1], axis=-1)
    return r, inside


def sphere_map_from_panorama(pano: Texture, size: int) -> Texture:
    """Blythe's sphere-map generation: each texel looks up its reflected direction in the
    equirectangular panorama, with bilinear filtering (u wraps)."""
    r, _ = sphere_map_directions(size)
    u, v = direction_to_equirect(r)
    img = sample_bilinear(pano.pixels.astype(np.float64), u, v, wrap_u=True)
    return Texture.of(img)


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
        return sphere_map_from_panorama(pano, spec.size)

    def frozen() -> Texture:
        tex = make()
        tex.pixels.flags.writeable = False
        return tex

    tex = TEXTURE_CACHE.get_or_make(spec_key(spec), frozen)
    if tex.width > limits.texture_side or tex.height > limits.texture_side:
        raise SceneError.at(pointer, "the texture exceeds the size limit")
    return tex
