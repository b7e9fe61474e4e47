"""Blender (the ``bpy`` module) as an independent renderer of a Texgen usdz (DESIGN §26):
import the file, render frame 0 with Cycles from the USD camera, write an RGBA PNG.

    python blender_render.py SCENE.usdz OUT.png WIDTH HEIGHT [SAMPLES]

Run by the Python that has bpy (Blender's own, PyPI's ``bpy`` for Python 3.11); Texgen's
environment need not have it. The world is black and the view transform "Standard", so a
pixel is the surface's emission (Texgen shades unlit) encoded as sRGB; the pixel filter is
narrow (a box of about one pixel), as a rasteriser's sample is."""

from __future__ import annotations

import sys

import bpy


def main(argv: list[str]) -> None:
    usdz, out, width, height = argv[0], argv[1], int(argv[2]), int(argv[3])
    samples = int(argv[4]) if len(argv) > 4 else 16
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.usd_import(filepath=usdz)
    scene = bpy.context.scene
    cameras = [o for o in scene.objects if o.type == "CAMERA" and o.name.lower() == "camera"]
    if not cameras:
        raise SystemExit(f"no camera named Camera in {usdz}: {[o.name for o in scene.objects]}")
    scene.camera = cameras[0]
    scene.frame_set(int(scene.frame_start))
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.cycles.filter_width = 0.5
    scene.cycles.max_bounces = 0
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.image_settings.color_depth = "8"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
    scene.world = world
    scene.render.filepath = out
    bpy.ops.render.render(write_still=True)


if __name__ == "__main__":
    main(sys.argv[1:])
