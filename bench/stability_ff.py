"""Mesa's fixed-function pipeline on one hard case (run by bench/stability.py in its own
process: a PyOpenGL EGL compatibility context beside moderngl's core one would share state).

Reads an .npz with positions, normals, uvs (optional), indices, modelview, projection,
texture (h, w, 4 float32), mode (uv | eye_linear | sphere_map), texmat (4 × 4, applied by the
texture matrix), filter (nearest | linear), size; writes the float RGBA frame (top row first)
to the path given second.

    python bench/stability_ff.py CASE.npz FRAME.npy
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("EGL_PLATFORM", "surfaceless")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from fixed_function import make_context, target
from OpenGL import GL


def main() -> None:
    case = np.load(sys.argv[1])
    size = int(case["size"])
    make_context()
    target(size, 0)
    GL.glClearColor(0, 0, 0, 0)
    pos = np.ascontiguousarray(case["positions"], dtype=np.float32)
    nrm = np.ascontiguousarray(case["normals"], dtype=np.float32)
    idx = np.ascontiguousarray(case["indices"], dtype=np.uint32)
    GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
    GL.glVertexPointer(3, GL.GL_FLOAT, 0, pos)
    GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
    GL.glNormalPointer(GL.GL_FLOAT, 0, nrm)
    mode = str(case["mode"])
    if mode == "uv":
        uv = np.ascontiguousarray(case["uvs"], dtype=np.float32)
        GL.glEnableClientState(GL.GL_TEXTURE_COORD_ARRAY)
        GL.glTexCoordPointer(2, GL.GL_FLOAT, 0, uv)
    img = np.ascontiguousarray(case["texture"][::-1], dtype=np.float32)  # GL: bottom row first
    h, w = img.shape[:2]
    tex = GL.glGenTextures(1)
    GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
    GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA32F, w, h, 0, GL.GL_RGBA, GL.GL_FLOAT, img)
    filt = GL.GL_NEAREST if str(case["filter"]) == "nearest" else GL.GL_LINEAR
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, filt)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, filt)
    wrap = GL.GL_REPEAT if mode == "uv" else GL.GL_CLAMP_TO_BORDER
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_S, wrap)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_T, wrap)
    GL.glTexEnvi(GL.GL_TEXTURE_ENV, GL.GL_TEXTURE_ENV_MODE, GL.GL_REPLACE)
    GL.glEnable(GL.GL_TEXTURE_2D)
    GL.glEnable(GL.GL_DEPTH_TEST)
    GL.glEnable(GL.GL_NORMALIZE)
    GL.glMatrixMode(GL.GL_PROJECTION)
    GL.glLoadMatrixd(np.asarray(case["projection"]).T)
    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadIdentity()
    if mode == "eye_linear":
        for k in range(4):
            plane = [0.0, 0.0, 0.0, 0.0]
            plane[k] = 1.0
            GL.glTexGeni(GL.GL_S + k, GL.GL_TEXTURE_GEN_MODE, GL.GL_EYE_LINEAR)
            GL.glTexGendv(GL.GL_S + k, GL.GL_EYE_PLANE, plane)
            GL.glEnable(GL.GL_TEXTURE_GEN_S + k)
    elif mode == "sphere_map":
        for k in range(2):
            GL.glTexGeni(GL.GL_S + k, GL.GL_TEXTURE_GEN_MODE, GL.GL_SPHERE_MAP)
            GL.glEnable(GL.GL_TEXTURE_GEN_S + k)
    GL.glLoadMatrixd(np.asarray(case["modelview"]).T)
    GL.glMatrixMode(GL.GL_TEXTURE)
    GL.glLoadMatrixd(np.asarray(case["texmat"]).T)
    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
    GL.glDrawElements(GL.GL_TRIANGLES, idx.size, GL.GL_UNSIGNED_INT, idx)
    GL.glFinish()
    raw = GL.glReadPixels(0, 0, size, size, GL.GL_RGBA, GL.GL_FLOAT)
    frame = np.frombuffer(raw, dtype=np.float32).reshape(size, size, 4)[::-1]
    assert GL.glGetError() == GL.GL_NO_ERROR
    np.save(sys.argv[2], frame)


if __name__ == "__main__":
    main()
