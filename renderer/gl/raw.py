"""The one GL call moderngl does not expose: GL_MIRRORED_REPEAT on a sampler."""

from __future__ import annotations

import ctypes
from functools import cache
from typing import Any

GL_TEXTURE_WRAP_S = 0x2802
GL_TEXTURE_WRAP_T = 0x2803
GL_MIRRORED_REPEAT = 0x8370


@cache
def _sampler_parameteri() -> Any:
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    address = egl.eglGetProcAddress(b"glSamplerParameteri")
    if not address:
        raise RuntimeError("glSamplerParameteri is not available")
    proto = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint, ctypes.c_int)
    return proto(address)


def set_mirrored_repeat(sampler_glo: int) -> None:
    fn = _sampler_parameteri()
    fn(sampler_glo, GL_TEXTURE_WRAP_S, GL_MIRRORED_REPEAT)
    fn(sampler_glo, GL_TEXTURE_WRAP_T, GL_MIRRORED_REPEAT)
