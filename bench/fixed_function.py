"""The peer: Mesa's fixed-function pipeline (PyOpenGL, EGL compatibility context) drawing the
benchmark sphere with glTexGen (SPHERE_MAP; EYE_LINEAR with the texture matrix for the
projector; the texture matrix on the mesh UVs for the matrix effect) into a float target.
Prints one JSON line: median ms per frame per effect. Run by bench/render.py.

    python bench/fixed_function.py SIZE SUBDIVISIONS MSAA RUNS
"""

from __future__ import annotations

import ctypes
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("EGL_PLATFORM", "surfaceless")  # Mesa: no display server
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np
from OpenGL import EGL, GL

from renderer import transforms as tf
from renderer.meshes import builtin_mesh
from schemas.mesh import BuiltinMesh


def make_context() -> None:
    dpy = EGL.eglGetDisplay(EGL.EGL_DEFAULT_DISPLAY)
    major, minor = EGL.EGLint(), EGL.EGLint()
    if not EGL.eglInitialize(dpy, ctypes.pointer(major), ctypes.pointer(minor)):
        raise RuntimeError("eglInitialize failed")
    attrs = [
        EGL.EGL_SURFACE_TYPE,
        EGL.EGL_PBUFFER_BIT,
        EGL.EGL_RENDERABLE_TYPE,
        EGL.EGL_OPENGL_BIT,
        EGL.EGL_NONE,
    ]
    config = EGL.EGLConfig()
    n = EGL.EGLint()
    EGL.eglChooseConfig(
        dpy, (EGL.EGLint * len(attrs))(*attrs), ctypes.pointer(config), 1, ctypes.pointer(n)
    )
    EGL.eglBindAPI(EGL.EGL_OPENGL_API)
    ctx = EGL.eglCreateContext(dpy, config, EGL.EGL_NO_CONTEXT, None)
    surf_attrs = [EGL.EGL_WIDTH, 16, EGL.EGL_HEIGHT, 16, EGL.EGL_NONE]
    surf = EGL.eglCreatePbufferSurface(dpy, config, (EGL.EGLint * 5)(*surf_attrs))
    if not EGL.eglMakeCurrent(dpy, surf, surf, ctx):
        raise RuntimeError("eglMakeCurrent failed")


def target(size: int, msaa: int) -> None:
    fbo = GL.glGenFramebuffers(1)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
    color, depth = GL.glGenRenderbuffers(2)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, color)
    GL.glRenderbufferStorageMultisample(GL.GL_RENDERBUFFER, msaa, GL.GL_RGBA32F, size, size)
    GL.glFramebufferRenderbuffer(
        GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, color
    )
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
    GL.glRenderbufferStorageMultisample(
        GL.GL_RENDERBUFFER, msaa, GL.GL_DEPTH_COMPONENT24, size, size
    )
    GL.glFramebufferRenderbuffer(
        GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, depth
    )
    assert GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) == GL.GL_FRAMEBUFFER_COMPLETE
    GL.glViewport(0, 0, size, size)


def main() -> None:
    size, subdivisions, msaa, runs = (int(a) for a in sys.argv[1:5])
    make_context()
    target(size, msaa)
    mesh = builtin_mesh(BuiltinMesh(builtin="sphere", subdivisions=subdivisions))
    pos = np.ascontiguousarray(mesh.positions, dtype=np.float32)
    nrm = np.ascontiguousarray(mesh.normals, dtype=np.float32)
    uv = np.ascontiguousarray(mesh.uvs, dtype=np.float32)
    idx = np.ascontiguousarray(mesh.indices, dtype=np.uint32)
    bufs = GL.glGenBuffers(4)
    for buf, arr, kind in zip(
        bufs,
        (pos, nrm, uv, idx),
        (GL.GL_ARRAY_BUFFER,) * 3 + (GL.GL_ELEMENT_ARRAY_BUFFER,),
        strict=True,
    ):
        GL.glBindBuffer(kind, buf)
        GL.glBufferData(kind, arr.nbytes, arr, GL.GL_STATIC_DRAW)
    GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, bufs[0])
    GL.glVertexPointer(3, GL.GL_FLOAT, 0, None)
    GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, bufs[1])
    GL.glNormalPointer(GL.GL_FLOAT, 0, None)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, bufs[2])
    GL.glTexCoordPointer(2, GL.GL_FLOAT, 0, None)
    # a 512² checker with mipmaps, as in the texgen run
    c = (np.arange(512) + 0.5) / 512
    s, t = np.meshgrid(c, c)
    on = ((np.floor(s * 8) + np.floor(t * 8)) % 2)[..., None]
    img = np.concatenate([np.repeat(0.1 + 0.8 * on, 3, -1), np.ones((512, 512, 1))], -1)
    tex = GL.glGenTextures(1)
    GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
    GL.glTexImage2D(
        GL.GL_TEXTURE_2D,
        0,
        GL.GL_RGBA16F,
        512,
        512,
        0,
        GL.GL_RGBA,
        GL.GL_FLOAT,
        img.astype(np.float32),
    )
    GL.glGenerateMipmap(GL.GL_TEXTURE_2D)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR_MIPMAP_LINEAR)
    GL.glEnable(GL.GL_TEXTURE_2D)
    GL.glEnable(GL.GL_DEPTH_TEST)
    view = tf.look_at([0, 0, 3], [0, 0, 0], [0, 1, 0])
    proj = tf.perspective(45, 1, 0.1, 100)
    GL.glMatrixMode(GL.GL_PROJECTION)
    GL.glLoadMatrixd(proj.T)
    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadMatrixd(view.T)
    results = {}
    for effect in ("matrix", "projector", "sphere_map"):
        for coord in (GL.GL_S, GL.GL_T, GL.GL_R, GL.GL_Q):
            GL.glDisable(GL.GL_TEXTURE_GEN_S + (coord - GL.GL_S))
        GL.glDisableClientState(GL.GL_TEXTURE_COORD_ARRAY)
        GL.glMatrixMode(GL.GL_TEXTURE)
        GL.glLoadIdentity()
        if effect == "matrix":
            GL.glEnableClientState(GL.GL_TEXTURE_COORD_ARRAY)
        elif effect == "sphere_map":
            for coord in (GL.GL_S, GL.GL_T):
                GL.glTexGeni(coord, GL.GL_TEXTURE_GEN_MODE, GL.GL_SPHERE_MAP)
                GL.glEnable(GL.GL_TEXTURE_GEN_S + (coord - GL.GL_S))
        else:
            # EYE_LINEAR with identity planes, specified under an identity modelview: the
            # generated coordinate is the eye-space position; the texture matrix maps it.
            GL.glMatrixMode(GL.GL_MODELVIEW)
            GL.glPushMatrix()
            GL.glLoadIdentity()
            for k, coord in enumerate((GL.GL_S, GL.GL_T, GL.GL_R, GL.GL_Q)):
                plane = [0.0, 0.0, 0.0, 0.0]
                plane[k] = 1.0
                GL.glTexGeni(coord, GL.GL_TEXTURE_GEN_MODE, GL.GL_EYE_LINEAR)
                GL.glTexGendv(coord, GL.GL_EYE_PLANE, plane)
                GL.glEnable(GL.GL_TEXTURE_GEN_S + k)
            GL.glPopMatrix()
            GL.glMatrixMode(GL.GL_TEXTURE)
            m = (
                tf.texture_bias()
                @ tf.perspective(40, 1, 0.1, 100)
                @ tf.look_at([1.5, 2, 3], [0, 0, 0], [0, 1, 0])
                @ np.linalg.inv(view)
            )
            GL.glLoadMatrixd(m.T)
        GL.glMatrixMode(GL.GL_MODELVIEW)
        frame = [0]

        def draw(effect: str = effect, frame: list[int] = frame) -> None:
            frame[0] += 1
            if effect == "matrix":
                GL.glMatrixMode(GL.GL_TEXTURE)
                GL.glLoadIdentity()
                GL.glTranslated(0.1 * frame[0] / 24 % 1.0, 0, 0)
                GL.glMatrixMode(GL.GL_MODELVIEW)
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
            GL.glDrawElements(GL.GL_TRIANGLES, idx.size, GL.GL_UNSIGNED_INT, None)
            GL.glFinish()

        draw()
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            draw()
            times.append((time.perf_counter() - start) * 1e3)
        results[effect] = statistics.median(times)
        assert GL.glGetError() == GL.GL_NO_ERROR
    print(json.dumps(results))


if __name__ == "__main__":
    main()
