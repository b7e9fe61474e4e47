"""GL calls made through ctypes: a sampler's wrap mode per axis (moderngl sets both axes at
once and has no GL_MIRRORED_REPEAT), and glFinish without the GIL (moderngl holds the GIL while
it waits for the GPU, or for llvmpipe's threads, which starves the encoder threads; ctypes
releases it for the call)."""

from __future__ import annotations

import ctypes
from functools import cache
from typing import Any

GL_TEXTURE_WRAP_S = 0x2802
GL_TEXTURE_WRAP_T = 0x2803
WRAP = {  # schemas.layers.Address → GL
    "repeat": 0x2901,  # GL_REPEAT
    "mirror": 0x8370,  # GL_MIRRORED_REPEAT
    "edge": 0x812F,  # GL_CLAMP_TO_EDGE
    "border": 0x812D,  # GL_CLAMP_TO_BORDER
}


@cache
def _proc(name: bytes) -> int:
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    address = egl.eglGetProcAddress(name)
    if not address:
        raise RuntimeError(f"{name.decode()} is not available")
    return int(address)


@cache
def _sampler_parameteri() -> Any:
    proto = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint, ctypes.c_int)
    return proto(_proc(b"glSamplerParameteri"))


@cache
def _finish() -> Any:
    return ctypes.CFUNCTYPE(None)(_proc(b"glFinish"))


def finish_without_gil() -> None:
    """glFinish on the current context, with the GIL released while it waits."""
    _finish()()


def set_wrap(sampler_glo: int, along_s: str, along_t: str) -> None:
    """The sampler's address mode along s and along t."""
    fn = _sampler_parameteri()
    fn(sampler_glo, GL_TEXTURE_WRAP_S, WRAP[along_s])
    fn(sampler_glo, GL_TEXTURE_WRAP_T, WRAP[along_t])


GL_SAMPLES = 0x80A9


@cache
def _get_integerv() -> Any:
    proto = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.POINTER(ctypes.c_int))
    return proto(_proc(b"glGetIntegerv"))


def bound_samples() -> int:
    """GL_SAMPLES of the bound draw framebuffer: what the driver gave (llvmpipe turns a
    request for 2 into 4), not what was asked."""
    value = ctypes.c_int(0)
    _get_integerv()(GL_SAMPLES, ctypes.byref(value))
    return int(value.value)
