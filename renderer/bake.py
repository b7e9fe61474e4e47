"""Bakes (DESIGN §14): a layer into the mesh's UV space, its gutters filled, written as
``bake_layer{i}.png|exr``. The drawing is GL's (``renderer.gl.bake``); the gutter fill and
the files are here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from renderer import encode
from schemas.output import Bake
from schemas.scene import Scene

if TYPE_CHECKING:
    import moderngl

    from renderer.env import Env
    from renderer.gl.programs import ProgramCache

F32 = NDArray[np.float32]


@dataclass
class Bakes:
    """What a job's bakes wrote: the files, per bake its facts for report.json (texels
    covered and applied, non-finite texels, uploads), and the images by layer when they were
    kept (for scene.glb)."""

    files: list[str] = field(default_factory=list)
    facts: list[dict[str, Any]] = field(default_factory=list)
    images: dict[int, F32] = field(default_factory=dict)


def dilate(color: F32, covered: NDArray[np.bool_], padding: int) -> F32:
    """``color`` with each texel no triangle covers, within ``padding`` texels (Euclidean) of
    one that is, taking that nearest covered texel's value (RGBA: a texel where the layer
    does not apply carries its alpha 0 outwards too); farther texels stay 0. Filtering and
    mip levels of the bake then read the chart's own colour across its seams."""
    if padding <= 0 or covered.all() or not covered.any():
        return color
    from scipy.ndimage import distance_transform_edt

    dist, (iy, ix) = distance_transform_edt(~covered, return_indices=True)
    fill = (~covered) & (dist <= padding)
    out = color.copy()
    out[fill] = color[iy[fill], ix[fill]]
    return out


def write_bake(path: Path, image: F32, bake: Bake, scene: Scene, png_compression: int = 6) -> int:
    """Write one bake as the frames are written (``png_bits``, ``exr_type``, the PNG
    compression level); the number of non-finite texels replaced by 0 (the tests hold it 0)."""
    image, bad = encode.sanitize(image)
    encode.write_image(path, image, bake.format, scene.output, png_compression)
    return bad


def bake_layers(
    scene: Scene,
    env: Env,
    out_dir: Path,
    ctx: moderngl.Context,
    programs: ProgramCache,
    *,
    keep: bool = False,
    png_compression: int = 6,
) -> Bakes:
    """Every bake the scene asks for, at frame 0's time (and camera); with ``keep`` the
    images are kept too."""
    from renderer.gl.bake import draw_bake

    t0 = scene.times()[0]
    out = Bakes()
    for bake in scene.output.bake:
        layer = scene.layers[bake.layer]
        color, covered, applies, uploaded = draw_bake(
            ctx, programs, layer, env, bake.shape, scene.knobs(), t0
        )
        image = dilate(color, covered, bake.padding)
        name = bake.file_name()
        bad = write_bake(out_dir / name, image, bake, scene, png_compression)
        out.files.append(name)
        if keep:
            out.images[bake.layer] = image
        texels = covered.size
        out.facts.append(
            {
                "layer": bake.layer,
                "file": name,
                "size": list(bake.shape),
                "covered": round(float(covered.sum()) / texels, 6),
                "applies": round(float(applies.sum()) / texels, 6),
                "nonfinite_texels": bad,
                "attributes_uploaded": uploaded,
            }
        )
    return out
