"""The anisotropy a sampler gets (DESIGN §22: no frame costs more than 20× the same frame at
anisotropy 1), behind the knob ``quality.software_anisotropy``.

Why a software rasteriser is different: llvmpipe's anisotropic filter (Mesa's gallivm,
``lp_build_sample_aniso``; softpipe's ``img_filter_2d_ewa`` is the same) is an EWA filter
after Heckbert: per pixel it scans every texel of the bounding box of the footprint ellipse
in the mip level it picks from the minor axis, and a vector of 8 pixels runs as long as its
largest box. The maximum anisotropy only picks the level; it does not bound the box. Without
a mip chain (``nearest``, ``linear``) the level is always the base level, so the box is the
whole footprint: a minified or edge-on texture — a 100k-triangle sphere drawn at 48², whose
sliver triangles have huge coordinate derivatives — scans thousands of texels a pixel, and a
48² frame at anisotropy 2 took 442 s against 0.05 s at anisotropy 1 (Mesa 22.3.6). With a mip
chain the box is bounded only while the footprint is within the top level: coordinates that
repeat the texture 100 times across a 48² sphere cost 228× at anisotropy 16 (trilinear).
No bound on the driver's side can be set from here, so the default filters isotropically on
a software rasteriser; a GPU's fixed-function filter takes a bounded number of taps and
keeps the anisotropy asked for."""

from __future__ import annotations

from typing import Protocol

SOFTWARE = ("llvmpipe", "softpipe")
"""GL_RENDERER names of the rasterisers whose anisotropic filter scans the footprint."""


class _Context(Protocol):
    @property
    def info(self) -> dict[str, object]: ...
    @property
    def max_anisotropy(self) -> float: ...


def software(renderer: str) -> bool:
    """Whether ``renderer`` (GL_RENDERER) is a rasteriser whose anisotropic filter is
    unbounded in cost."""
    return any(name in renderer for name in SOFTWARE)


def anisotropy(asked: int, renderer: str, max_anisotropy: float, mode: str) -> float:
    """The sampler's maximum anisotropy for ``asked`` (a layer's, or the quality knob's):
    1 on a software rasteriser under ``mode`` ``isotropic``; otherwise ``asked`` within what
    the GL offers (``max_anisotropy``)."""
    if mode == "isotropic" and software(renderer):
        return 1.0
    return float(min(asked, max_anisotropy))


def sampler_anisotropy(ctx: _Context, asked: int, mode: str) -> float:
    """``anisotropy`` for the GL of ``ctx``."""
    return anisotropy(asked, str(ctx.info["GL_RENDERER"]), ctx.max_anisotropy, mode)
