"""The quality knobs and their presets (DESIGN §7)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.base import IntegerOnly, IntegerSchema, Strict


class QualityKnobs(Strict):
    """What accuracy costs (DESIGN §7; measured in docs/accuracy-cost.md).

    - ``texgen_stage``: ``vertex`` computes coordinates per vertex and interpolates them (the
      fixed-function way); ``fragment`` interpolates the inputs (position, normal) and computes
      per pixel, which removes the sphere map's interpolation error on coarse meshes.
    - ``projective_divide``: ``fragment`` divides (s, t) by q per pixel (correct);
      ``vertex`` divides per vertex and interpolates the quotient: the affine artifact, shown
      for comparison.
    - ``msaa``: samples per pixel (clamped to what the GL offers; the report says what was used).
    - ``supersample``: render at 1×, 2× or 4× the size and box-filter down.
    - ``filter``: ``layer`` keeps each layer's own filter; otherwise overrides every layer's.
    - ``anisotropy``: overrides every layer's maximum anisotropy (``null`` keeps theirs).
    - ``software_anisotropy``: ``isotropic`` samples at anisotropy 1 on a software rasteriser
      (llvmpipe), whose anisotropic filter has no bounded cost (renderer/anisotropy.py);
      ``driver`` keeps the driver's filter as asked there (minutes a frame at worst).
    - ``coords_precision``: of the exported coordinates.
    - ``frame_coherence``: ``auto`` draws a static view (mesh, model, camera, viewport and
      every projector's pose the same at all frame times) with more than one distinct frame
      time from a visibility buffer rasterised once: each frame is a full-screen re-shade
      (DESIGN §21); ``off`` draws every frame forward.
    """

    texgen_stage: Literal["vertex", "fragment"] = "vertex"
    projective_divide: Literal["fragment", "vertex"] = "fragment"
    msaa: Annotated[Literal[0, 2, 4, 8], IntegerOnly, IntegerSchema] = 4
    supersample: Annotated[Literal[1, 2, 4], IntegerOnly, IntegerSchema] = 1
    filter: Literal["layer", "nearest", "linear", "trilinear"] = "layer"
    anisotropy: int | None = Field(None, ge=1, le=16)
    software_anisotropy: Literal["isotropic", "driver"] = "isotropic"
    coords_precision: Literal["f32", "f64"] = "f64"
    frame_coherence: Literal["auto", "off"] = "auto"


PRESETS: dict[str, QualityKnobs] = {
    # cheapest: one sample, per-vertex texgen, bilinear without mipmaps, float32 export
    "draft": QualityKnobs(msaa=0, filter="linear", coords_precision="f32"),
    # the default: 4× MSAA, per-vertex texgen, each layer's own filter
    "balanced": QualityKnobs(msaa=4, coords_precision="f64"),
    # per-pixel texgen, 8× MSAA (or the most the GL has) and 2× supersampling, 16× anisotropy
    "exact": QualityKnobs(
        texgen_stage="fragment", msaa=8, supersample=2, anisotropy=16, coords_precision="f64"
    ),
}
