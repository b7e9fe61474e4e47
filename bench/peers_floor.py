"""The floor of bench/peers.py: the same draw as Texgen's job with nothing else — a hand-written
shader (uv + scroll), an RGBA8 4× MSAA target resolved into RGBA8, read back, fpng PNG.

    python bench/peers_floor.py OBJ TEXTURE.png OUT_DIR FRAMES SIDE
"""

from __future__ import annotations

import sys
from pathlib import Path

import fpng
import moderngl
import numpy as np
import trimesh
from PIL import Image

VERT = """
#version 330
uniform mat4 u_mvp;
uniform vec2 u_scroll;
in vec3 in_pos;
in vec2 in_uv;
out vec2 v_uv;
void main() { v_uv = in_uv + u_scroll; gl_Position = u_mvp * vec4(in_pos, 1.0); }
"""
FRAG = """
#version 330
uniform sampler2D u_tex;
in vec2 v_uv;
out vec4 f_color;
void main() { f_color = texture(u_tex, v_uv); }
"""


def main() -> None:
    obj, tex_path, out, frames, side = sys.argv[1:6]
    n, side_px = int(frames), int(side)
    mesh = trimesh.load(obj, process=False, force="mesh")
    pos = np.asarray(mesh.vertices, dtype="f4")
    uv = np.asarray(mesh.visual.uv, dtype="f4")
    idx = np.asarray(mesh.faces, dtype="i4")
    ctx = moderngl.create_standalone_context(backend="egl")
    prog = ctx.program(vertex_shader=VERT, fragment_shader=FRAG)
    vao = ctx.vertex_array(
        prog,
        [(ctx.buffer(pos.tobytes()), "3f", "in_pos"), (ctx.buffer(uv.tobytes()), "2f", "in_uv")],
        ctx.buffer(idx.tobytes()),
    )
    img = Image.open(tex_path).convert("RGBA").transpose(Image.Transpose.FLIP_TOP_BOTTOM)
    tex = ctx.texture(img.size, 4, img.tobytes())
    tex.build_mipmaps()
    tex.use(0)
    eye = np.array([0.0, 0.6, 3.0])
    f = -eye / np.linalg.norm(eye)
    r = np.cross(f, [0, 1, 0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = r, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    t = 1 / np.tan(np.radians(45) / 2)
    proj = np.zeros((4, 4))
    proj[0, 0] = proj[1, 1] = t
    proj[2, 2], proj[2, 3], proj[3, 2] = -100.1 / 99.9, -20 / 99.9, -1
    prog["u_mvp"].write((proj @ view).T.astype("f4").tobytes())
    msaa = ctx.framebuffer(
        ctx.renderbuffer((side_px, side_px), 4, samples=4),
        ctx.depth_renderbuffer((side_px, side_px), samples=4),
    )
    resolved = ctx.framebuffer(ctx.renderbuffer((side_px, side_px), 4))
    ctx.enable(moderngl.DEPTH_TEST)
    for k in range(n):
        prog["u_scroll"].value = (0.1 * k / 24, 0.0)
        msaa.use()
        msaa.clear(0, 0, 0, 0, depth=1.0)
        vao.render()
        ctx.copy_framebuffer(resolved, msaa)
        frame = np.frombuffer(resolved.read(components=4), dtype=np.uint8)
        frame = frame.reshape(side_px, side_px, 4)[::-1]
        (Path(out) / f"frame_{k:04d}.png").write_bytes(fpng.from_ndarray(frame))


if __name__ == "__main__":
    main()
