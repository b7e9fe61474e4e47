"""The reference renderer: what a frame should be, in float64, sharing no texgen code with the
GL path (the GLSL snippets).

GL contributes only visibility: which triangle covers each sample point (``gl/visibility``).
Everything after is float64 numpy on the float64 scene:

1. perspective-correct barycentrics of the sample on that triangle, solved from its float64
   clip-space vertices (not GL's interpolation);
2. per-sample interpolation of the per-vertex inputs (centred position, normal, uv);
3. per-fragment texgen on them (``renderer.texgen``: the projective divide per sample, the
   sphere-map formula on the interpolated, renormalised normal);
4. float64 texture sampling with the layer's filter and address semantics (nearest; bilinear;
   trilinear with the mip level from the derivative of (s, t) over one output pixel, taken by
   re-solving the barycentrics one pixel to the side and above on the triangle's plane), by
   each layer's effect (``Effect.texels``; ``renderer.sampling``);
5. the layers combined as the shader combines them, background where nothing is drawn;
6. coverage: ``samples`` × ``samples`` sample points per pixel, averaged (box filter).

Textures are sampled from their float32 decoded pixels (GL samples a half-float copy); mip
levels are 2 × 2 box averages (odd sizes average the last row/column with itself).
Anisotropic filtering is not modelled: the reference is isotropic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from renderer import texgen
from renderer.effects.base import Fragment
from renderer.effects.registry import effect_of
from renderer.env import Env, Surface
from renderer.sampling import Chains
from schemas.layers import LayerBase
from schemas.scene import Scene

F64 = NDArray[np.float64]
Mask = NDArray[np.bool_]
Ints = NDArray[np.integer[Any]]


def sample_points(width: int, height: int, samples: int) -> tuple[F64, F64]:
    """NDC (x, y) of the sample grid, (height·s, width·s), row 0 = the bottom."""
    xs = ((np.arange(width * samples) + 0.5) / (width * samples)) * 2 - 1
    ys = ((np.arange(height * samples) + 0.5) / (height * samples)) * 2 - 1
    x, y = np.meshgrid(xs, ys)
    return x, y


def barycentrics(clip: F64, tri: Ints, x: F64, y: F64) -> F64:
    """Perspective-correct barycentrics (n, 3) of NDC points (x, y) on triangles ``tri`` (n, 3)
    of the clip-space vertices ``clip`` (V, 4): the b with Σ b (X − xW) = Σ b (Y − yW) = 0 and
    Σ b = 1 (they weight object-space attributes directly)."""
    c = clip[tri]  # (n, 3, 4)
    r1 = c[..., 0] - x[:, None] * c[..., 3]
    r2 = c[..., 1] - y[:, None] * c[..., 3]
    b = np.cross(r1, r2)
    total = b.sum(axis=1, keepdims=True)
    total = np.where(np.abs(total) > 1e-300, total, 1.0)
    return np.asarray(b / total)


def interpolate(env: Env, tri: NDArray[np.int64], b: F64) -> Surface:
    mesh = env.mesh
    idx = mesh.indices[tri]  # (n, 3) vertex ids

    def lerp(a: F64) -> F64:
        return np.asarray(np.einsum("nk,nkc->nc", b, a[idx]))

    uv = lerp(mesh.uvs) if mesh.uvs is not None else None
    return Surface(lerp(env.centred), lerp(mesh.normals), uv)


# --------------------------------------------------------------------------- texgen per sample


def layer_fragment(layer: LayerBase, env: Env, s: Surface, t: float) -> Fragment:
    """Per sample: the (s, t) the layer samples, where it applies, and its colour scale —
    the layer's effect computes them (``renderer.effects``)."""
    return effect_of(layer).fragment(layer, env, s, t)


# --------------------------------------------------------------------------- frame


def combine(mode: str, c: F64, s: F64, k: float) -> F64:
    """The shader's combine_* functions, per sample."""
    a = s[:, 3:4]
    if mode == "modulate":
        return np.asarray(c * (1.0 + (s - 1.0) * k))
    if mode == "add":
        return np.column_stack([c[:, :3] + s[:, :3] * a * k, c[:, 3]])
    if mode == "mix":
        wa = np.clip(a * k, 0.0, 1.0)
        return np.column_stack([c[:, :3] * (1 - wa) + s[:, :3] * wa, c[:, 3]])
    wk = min(max(float(k), 0.0), 1.0)
    return np.asarray(c * (1 - wk) + s * wk)


@dataclass
class Reference:
    image: F64  # (h, w, 4) linear RGBA, top row first
    coverage: F64  # (h, w) fraction of samples covered
    samples: int


def render_reference(
    scene: Scene,
    env: Env,
    t: float,
    *,
    ctx: Any = None,
    samples: int = 4,
    stride: int = 1,
    chunk: int = 1 << 16,
) -> Reference:
    """The reference frame at time ``t``. ``stride`` > 1 evaluates only every stride-th pixel
    in each direction (the per-job accuracy report on large frames): the result is then
    (ceil(h / stride), ceil(w / stride)) and matches ``frame[::stride, ::stride]`` of a
    top-row-first frame."""
    from renderer.gl.context import get_context
    from renderer.gl.visibility import triangle_ids

    w, h = scene.output.width, scene.output.height
    ctx = ctx or get_context()
    ids = triangle_ids(ctx, env, w * samples, h * samples)
    x, y = sample_points(w, h, samples)
    if stride > 1:
        # keep the sample blocks of the pixels on the subgrid (counted from the top row)
        rows = (h - 1 - np.arange(0, h, stride))[::-1]
        cols = np.arange(0, w, stride)
        ri = (rows[:, None] * samples + np.arange(samples)).ravel()
        ci = (cols[:, None] * samples + np.arange(samples)).ravel()
        ids, x, y = (a[np.ix_(ri, ci)] for a in (ids, x, y))
        h, w = len(rows), len(cols)
    clip = texgen.apply(env.mvp, env.centred)
    layers = list(scene.layers)
    chains: Chains = {}  # mip chains, made by the effects that sample them
    base = np.array(scene.base_color, dtype=np.float64)
    out = np.tile(np.array(scene.output.background, dtype=np.float64), (ids.size, 1))
    flat_ids, fx, fy = ids.ravel(), x.ravel(), y.ravel()
    covered = np.flatnonzero(flat_ids >= 0)
    px_x, px_y = 2.0 / scene.output.width, 2.0 / scene.output.height  # one pixel in NDC
    trilinear = any(layer.filter == "trilinear" for layer in layers)
    for start in range(0, len(covered), chunk):
        sel = covered[start : start + chunk]
        tri = flat_ids[sel]
        surf = _surface(env, clip, tri, fx[sel], fy[sel])
        beside = None
        if trilinear:
            beside = (
                _surface(env, clip, tri, fx[sel] + px_x, fy[sel]),
                _surface(env, clip, tri, fx[sel], fy[sel] + px_y),
            )
        out[sel] = shade(layers, env, chains, surf, beside, t, base)
    img = out.reshape(h, samples, w, samples, 4).mean(axis=(1, 3))
    cov = (ids >= 0).reshape(h, samples, w, samples).mean(axis=(1, 3))
    return Reference(img[::-1].copy(), cov[::-1].copy(), samples)


def shade(
    layers: Sequence[LayerBase],
    env: Env,
    chains: Chains,
    surf: Surface,
    beside: tuple[Surface, Surface] | None,
    t: float,
    base: F64,
) -> F64:
    """The colour of each sample: the layers combined over ``base`` as the shader combines
    them. ``beside``: the surface one output pixel to the side and above, for the trilinear
    mip level. Each layer's effect samples its texture (``Effect.texels``)."""
    c = np.tile(base, (len(surf), 1))
    for layer in layers:
        effect = effect_of(layer)
        frag = effect.fragment(layer, env, surf, t)
        near = None
        if layer.filter == "trilinear":
            assert beside is not None
            near = (
                effect.fragment(layer, env, beside[0], t),
                effect.fragment(layer, env, beside[1], t),
            )
        tex = env.textures[layer.texture]
        texel = effect.texels(layer, tex, frag, near, chains)
        border = np.array(layer.border_color, dtype=np.float64)
        texel[:, :3] *= np.clip(frag.scale, 0.0, 1.0)[:, None]
        texel = np.where(frag.applies[:, None], texel, border)
        c = combine(layer.combine, c, texel, layer.strength)
    return c


def reference_coords(
    scene: Scene, env: Env, t: float, index: int, *, ctx: Any = None
) -> tuple[F64, NDArray[np.int64], Mask]:
    """Layer ``index``'s float64 (s, t) at each pixel centre (NaN where the layer does not
    apply: a projector's q ≤ ε or back-facing), the triangle there (−1: none),
    and the pixels whose 3 × 3 neighbourhood is all that triangle (silhouettes and edges
    excluded); top row first. Compare GL's probe where its triangle is the same."""
    from renderer.gl.context import get_context
    from renderer.gl.visibility import triangle_ids

    w, h = scene.output.width, scene.output.height
    ids = triangle_ids(ctx or get_context(), env, w, h)
    x, y = sample_points(w, h, 1)
    st = np.zeros((h, w, 2))
    sel = np.flatnonzero(ids.ravel() >= 0)
    clip = texgen.apply(env.mvp, env.centred)
    tri = ids.ravel()[sel]
    surf = _surface(env, clip, tri, x.ravel()[sel], y.ravel()[sel])
    frag = layer_fragment(scene.layers[index], env, surf, t)
    st.reshape(-1, 2)[sel] = np.where(frag.applies[:, None], frag.st, np.nan)
    pad = np.pad(ids, 1, constant_values=-1)
    same = ids >= 0
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            same &= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] == ids
    return st[::-1].copy(), ids[::-1].copy(), same[::-1].copy()


def _surface(env: Env, clip: F64, tri: NDArray[np.int64], x: F64, y: F64) -> Surface:
    b = barycentrics(clip, env.mesh.indices[tri], x, y)
    return interpolate(env, tri, b)


def psnr(rmse: float) -> float:
    return math.inf if rmse == 0 else 20 * math.log10(1.0 / rmse)
