"""The process's one GL context: headless EGL through moderngl, created in one function."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import Any

import moderngl

MESA_PACKAGES = "libegl1 libgl1-mesa-dri libegl-mesa0"
GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F

_lock = threading.Lock()
_context: moderngl.Context | None = None


class GLUnavailableError(RuntimeError):
    """No EGL/OpenGL 3.3 context could be created on this machine."""


def get_context(device_index: int | None = None) -> moderngl.Context:
    """The process's GL context, created on first use (EGL, headless, OpenGL ≥ 3.3 core).

    ``device_index`` (default ``TEXGEN_DEVICE_INDEX`` or 0) selects the EGL device (GPU).
    """
    global _context
    with _lock:
        if _context is None:
            index = (
                int(os.environ.get("TEXGEN_DEVICE_INDEX", "0"))
                if device_index is None
                else device_index
            )
            try:
                options: dict[str, Any] = {"backend": "egl", "device_index": index}
                _context = moderngl.create_context(standalone=True, require=330, **options)
                # cube maps filter across their faces' edges (DESIGN §12)
                _context.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
            except Exception as exc:  # glcontext raises bare Exceptions
                raise GLUnavailableError(
                    f"could not create a headless EGL OpenGL 3.3 context (device {index}): {exc}."
                    f" On Debian/Ubuntu install the Mesa EGL libraries: apt-get install"
                    f" {MESA_PACKAGES}"
                ) from None
        return _context


_closers: dict[int, list[Callable[[], None]]] = {}


def on_close(ctx: moderngl.Context, release: Callable[[], None]) -> None:
    """Call ``release`` when ``ctx`` goes (``close_context``): a per-context cache of GL
    objects lets them go and forgets the context."""
    _closers.setdefault(id(ctx), []).append(release)


def close_context() -> None:
    """Release the process's context, and first what the caches registered with ``on_close``
    hold (a worker's last act); a later ``get_context`` creates a new one."""
    global _context
    with _lock:
        ctx, _context = _context, None
        if ctx is None:
            return
        for release in reversed(_closers.pop(id(ctx), [])):
            release()
        idle = _idle.pop(id(ctx), None)
        if idle is not None:
            idle.release()
        ctx.release()


def renderer_string(ctx: moderngl.Context) -> str:
    info = ctx.info
    return f"{info['GL_RENDERER']} | {info['GL_VERSION']}"


def encoder_threads(ctx: moderngl.Context) -> int:
    """Encoder threads for a job: the cores the GL leaves free. llvmpipe renders on
    LP_NUM_THREADS threads (default: every core), so beside it one encoder thread (measured
    with bench/peers.py: two encoders on 2 cores cost ~4% of the job); a GPU leaves every
    core to the encoders."""
    import os

    cores = os.cpu_count() or 1
    if "llvmpipe" not in ctx.info["GL_RENDERER"]:
        return cores
    try:
        gl_threads = int(os.environ.get("LP_NUM_THREADS", cores))
    except ValueError:
        gl_threads = cores
    return max(1, cores - gl_threads)


_idle: dict[int, moderngl.Framebuffer] = {}


def idle_framebuffer(ctx: moderngl.Context) -> moderngl.Framebuffer:
    """A 1×1 framebuffer that lives as long as the context: bound before a job releases its
    own, so the context never points at a deleted framebuffer."""
    fbo = _idle.get(id(ctx))
    if fbo is None:
        fbo = _idle[id(ctx)] = ctx.framebuffer([ctx.renderbuffer((1, 1), 4)])
    return fbo
