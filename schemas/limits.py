"""Size limits (DESIGN §9), configurable through ``TEXGEN_LIMIT_*`` environment variables.

They are enforced before any work: the schema checks what the request itself states
(counts, sizes, frames, layers), the loaders check what is known only after a file's header
has been read (an image's decoded size, a mesh file's vertex count) before decoding it.
"""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Limits(BaseSettings):
    """Every limit of DESIGN §9 in one place."""

    model_config = SettingsConfigDict(env_prefix="TEXGEN_LIMIT_", frozen=True)

    body_bytes: int = Field(64 * 1024 * 1024, gt=0, description="largest request body")
    vertices: int = Field(2_000_000, gt=0, description="vertices in a mesh")
    triangles: int = Field(4_000_000, gt=0, description="triangles in a mesh")
    output_side: int = Field(4096, gt=0, description="largest output width or height")
    render_side: int = Field(8192, gt=0, description="largest side rendered (× supersample)")
    frames: int = Field(1000, gt=0, description="frames in a scene")
    layers: int = Field(8, gt=0, description="layers in a scene")
    texture_side: int = Field(8192, gt=0, description="largest texture width or height")
    texture_pixels: int = Field(64 * 1024 * 1024, gt=0, description="texture pixels in all")
    texcoords_bytes: int = Field(
        512 * 1024 * 1024, gt=0, description="largest texture-coordinate export"
    )
    builtin_subdivisions: int = Field(256, gt=0, description="largest builtin-mesh subdivision")
    work_pixels: int = Field(
        2**31,
        gt=0,
        description="frames × rendered pixels (× supersample²) of one job: the work budget",
    )
    output_bytes: int = Field(
        16 * 1024**3,
        gt=0,
        description="uncompressed bytes of one job's frames (every format, its bit depth)",
    )


DEFAULT_LIMITS = Limits()
