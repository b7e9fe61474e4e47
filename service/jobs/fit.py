"""A valid scene fits the GL (DESIGN §28): what the workers' GL can make, checked at submit
instead of failing after the work ("framebuffer is not complete" after 11.8 GB).

The limits are the workers' own: each embedded worker reports ``GL_MAX_TEXTURE_SIZE``,
``GL_MAX_RENDERBUFFER_SIZE`` and ``GL_MAX_SAMPLES`` when it starts, and the API takes the
smallest of them; until one has (or on a back-end whose workers do not report: Celery), the
settings ``gl_max_*`` stand in, by default llvmpipe's (Mesa 22: 16384, 16384, 4). ``/readyz``
publishes what is in force and where it came from.

Two rules of size, measured on llvmpipe (Mesa 22.3; tests/api/test_gl_fit.py holds the first
to the GL itself, ``bench/gl_memory.py`` prints the table behind the second):

- **One attachment of 2 GiB at most.** llvmpipe refuses a framebuffer ("not complete",
  INCOMPLETE_ATTACHMENT) whose colour attachment — RGBA float32, (width × supersample) ×
  (height × supersample) × samples, its sides padded to 64 — passes 2 GiB (16384 × 8192
  single-sampled is made, 16384 × 8193 is not; 8192 × 4096 at 4 samples is, × 4097 is not);
  it gives 4 samples for any MSAA asked for (2 included), so the samples counted are
  ``max_samples`` whenever ``msaa`` > 0. The 4096² scene with supersample 2 and MSAA 4 that
  failed after 11.8 GB asked for 4 GiB. No GL query tells this size: the setting
  ``gl_max_attachment_mb`` (default 2048) does.
- **Memory.** A worker's peak resident memory is at most about ``IDLE_BYTES`` +
  ``BYTES_PER_SAMPLE`` × samples (the MSAA colour and depth, the visibility buffer's ids and
  depth) + ``BYTES_PER_BIG_PIXEL`` × supersampled pixels (the resolve texture) +
  ``BYTES_PER_PIXEL`` × output pixels (read-back, encoders, coordinates): an upper bound of the
  measured table (llvmpipe touches only the tiles a scene covers, so most scenes use less). A
  scene whose estimate passes ``worker_memory_mb`` (else ``gl_memory_budget_mb``) is refused.

Each refusal names the knob that costs most: ``/quality/supersample``, ``/quality/msaa`` (or
``/quality`` for a preset), else ``/output/width``.
"""

from __future__ import annotations

from schemas import Scene
from schemas.errors import escape
from schemas.jobs import GLLimits, ProblemDetail
from schemas.texture import BuiltinTexture
from service.core.errors import ProblemError
from service.jobs.context import Services

MB = 1 << 20
IDLE_BYTES = 256 * MB
BYTES_PER_SAMPLE = 40
BYTES_PER_BIG_PIXEL = 16
BYTES_PER_PIXEL = 160
COLOUR_BYTES = 16  # one RGBA float32 sample of the draw target
NAMES = ("max_texture_size", "max_renderbuffer_size", "max_samples")


def limits(services: Services) -> GLLimits:
    """The GL limits submits are checked against: the workers' (the smallest over those that
    reported), else the settings'."""
    s = services.settings
    sizes = {
        "memory_budget_mb": s.worker_memory_mb or s.gl_memory_budget_mb,
        "max_attachment_mb": s.gl_max_attachment_mb,
    }
    reported = getattr(services.pool, "gl_limits", None)  # the embedded pool's workers
    got: dict[str, int] | None = reported() if reported is not None else None
    if got:
        return GLLimits(**got, **sizes, source="workers")
    return GLLimits(
        max_texture_size=s.gl_max_texture_size,
        max_renderbuffer_size=s.gl_max_renderbuffer_size,
        max_samples=s.gl_max_samples,
        **sizes,
        source="settings",
    )


def _per_pixel(scene: Scene, max_samples: int) -> int:
    """Samples a pixel gets: the GL's ``max_samples`` whenever the scene asks for MSAA
    (llvmpipe gives 4 for 2)."""
    return max(1, max_samples) if scene.knobs().msaa else 1


def samples(scene: Scene, max_samples: int) -> tuple[int, int]:
    """(samples, supersampled pixels) of the draw target."""
    big = scene.output.width * scene.output.height * scene.knobs().supersample ** 2
    return big * _per_pixel(scene, max_samples), big


def attachment_bytes(scene: Scene, max_samples: int) -> int:
    """The draw target's colour attachment as llvmpipe allocates it (sides padded to 64)."""
    ss = scene.knobs().supersample
    w, h = (-(-side * ss // 64) * 64 for side in (scene.output.width, scene.output.height))
    return w * h * _per_pixel(scene, max_samples) * COLOUR_BYTES


def estimate_bytes(scene: Scene, max_samples: int) -> int:
    """The worker's peak resident memory for ``scene`` at most (the rule above)."""
    n, big = samples(scene, max_samples)
    resolve = BYTES_PER_BIG_PIXEL * big if scene.knobs().supersample > 1 else 0
    pixels = scene.output.width * scene.output.height
    return IDLE_BYTES + BYTES_PER_SAMPLE * n + resolve + BYTES_PER_PIXEL * pixels


def _quality(scene: Scene, knob: str) -> str:
    return "/quality" if isinstance(scene.quality, str) else f"/quality/{knob}"


def _sides(scene: Scene, gl: GLLimits) -> list[tuple[str, str]]:
    side = min(gl.max_renderbuffer_size, gl.max_texture_size)
    out = []
    for name in ("width", "height"):
        big = getattr(scene.output, name) * scene.knobs().supersample
        if big > side:
            why = f"{name} × supersample = {big}: the workers' GL makes framebuffers of at most"
            out.append((f"/output/{name}", f"{why} {side} (GL_MAX_RENDERBUFFER_SIZE)"))
    for tex_name, tex in scene.textures.items():
        if isinstance(tex, BuiltinTexture) and tex.size > gl.max_texture_size:
            why = f"{tex.size}: the workers' GL makes textures of at most {gl.max_texture_size}"
            out.append((f"/textures/{escape(tex_name)}/size", why + " (GL_MAX_TEXTURE_SIZE)"))
    return out


def problems(scene: Scene, gl: GLLimits) -> list[tuple[str, str]]:
    """(pointer, why) for each way ``scene`` does not fit ``gl``."""
    out = _sides(scene, gl)
    knobs = scene.knobs()
    knob = "supersample" if knobs.supersample > 1 else "msaa" if knobs.msaa else None
    where = _quality(scene, knob) if knob else "/output/width"
    what = "size × supersample² × MSAA samples"
    colour = attachment_bytes(scene, gl.max_samples)
    if colour > gl.max_attachment_mb * MB:
        why = f"its draw target ({what}, RGBA float32) is {colour / MB:.0f} MB: the workers'"
        out.append((where, f"{why} GL makes attachments of {gl.max_attachment_mb} MB at most"))
    need = estimate_bytes(scene, gl.max_samples)
    if need > gl.memory_budget_mb * MB:
        out.append(
            (
                where,
                f"this framebuffer ({what}) needs up to {need / MB:.0f} MB in a"
                f" worker, over its {gl.memory_budget_mb} MB: a smaller output,"
                " supersample or msaa fits",
            )
        )
    return out


def check_fit(scene: Scene, services: Services, *, prefix: str = "", where: str = "") -> None:
    """422 naming each field that makes ``scene`` too big for the workers' GL."""
    found = problems(scene, limits(services))
    if found:
        errors = [ProblemDetail(pointer=prefix + p, message=where + m) for p, m in found]
        raise ProblemError(422, "the scene does not fit the workers' GL", errors=errors)
