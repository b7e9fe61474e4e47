"""The glb's animations over the frame times: the base texture's transform through
``KHR_animation_pointer`` channels, and a turntable as the camera node's translation and
rotation; the key times written once for all of them."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pygltflib as gl
from numpy.typing import NDArray

from renderer import transforms as tf
from renderer.env import view_matrix
from renderer.export.glb.accessors import Document, f32
from renderer.export.glb.materials import TRANSFORM, Base
from renderer.export.gltf_math import decompose, fits, transform_keys

if TYPE_CHECKING:
    from schemas.scene import Scene

F64 = NDArray[np.float64]

POINTER = "KHR_animation_pointer"
BASE_TEXTURE = "/materials/0/pbrMetallicRoughness/baseColorTexture/extensions/" + TRANSFORM


def key_times(times: list[float]) -> F64 | None:
    """The frame times as glTF key times (from 0: a negative start is shifted, and said so in
    extras), or None where they do not increase strictly as float32."""
    t = np.asarray(times, dtype=np.float64)
    if len(t) < 2 or not np.all(np.diff(t) > 0):
        return None
    t = t - min(t[0], 0.0)
    if not fits(t) or not np.all(np.diff(t.astype(np.float32)) > 0):
        return None
    return np.asarray(t, dtype=np.float64)


class Animations:
    """The animations of ``d`` over ``scene``'s frame times."""

    def __init__(self, d: Document, scene: Scene) -> None:
        self.d, self.scene = d, scene
        self.keys = key_times(scene.times())
        self.time_inputs: dict[bytes, int] = {}  # key times → their accessor

    def time_accessor(self, times: F64) -> int:
        """The accessor of these key times, written once for every animation that uses them."""
        key = times.tobytes()
        if key not in self.time_inputs:
            data = f32(times, "/frames", "a frame time")
            self.time_inputs[key] = self.d.buf.accessor(data, gl.SCALAR, bounds=True)
        return self.time_inputs[key]

    def _channels(
        self, inp: int, outputs: list[tuple[NDArray[np.float32], str, gl.AnimationChannelTarget]]
    ) -> tuple[list[gl.AnimationChannel], list[gl.AnimationSampler]]:
        """One LINEAR sampler and one channel per (values, accessor type, target)."""
        channels, samplers = [], []
        for values, kind, target in outputs:
            samplers.append(
                gl.AnimationSampler(
                    input=inp, output=self.d.buf.accessor(values, kind), interpolation="LINEAR"
                )
            )
            channels.append(gl.AnimationChannel(sampler=len(samplers) - 1, target=target))
        return channels, samplers

    def orbit(self, node: int) -> None:
        """A turntable: the camera node's translation and rotation at each frame's time."""
        times = self.keys
        if times is None:
            times = np.arange(len(self.scene.times()), dtype=np.float64) / self.scene.fps()
            self.d.notes.append(
                "the turntable is keyed at frame / fps (its frame times do not increase)"
            )
        poses = [tf.inverse_affine(view_matrix(self.scene, k)) for k in range(len(times))]
        assert all(p is not None for p in poses)  # a turntable's look-at views are rigid
        parts = [decompose(p) for p in poses if p is not None]
        assert all(p is not None for p in parts)
        t = f32([p[0] for p in parts if p is not None], "/camera/orbit", "the turntable's eye")
        q = np.array([p[1] for p in parts if p is not None])
        for k in range(1, len(q)):  # the shorter way round between keys
            if np.dot(q[k - 1], q[k]) < 0:
                q[k] = -q[k]
        q32 = np.ascontiguousarray(q, dtype=np.float32)  # unit quaternions
        outputs = [
            (values, kind, gl.AnimationChannelTarget(node=node, path=path))
            for path, values, kind in (("translation", t, gl.VEC3), ("rotation", q32, gl.VEC4))
        ]
        channels, samplers = self._channels(self.time_accessor(times), outputs)
        self.d.doc.animations.append(
            gl.Animation(name="turntable", channels=channels, samplers=samplers)
        )

    def base_texture(self, base: Base | None) -> None:
        """The base texture's transform at each key time, where it moves."""
        if base is None or len(base.carrier.transforms) < 2:
            return
        times = self.keys
        if times is None:
            self.d.notes.append(
                f"layer {base.index} moves but its frame times do not increase as float32"
                " keys: not animated"
            )
            return
        keys = transform_keys(base.carrier.transforms)
        if not all(fits(v) for v in keys.values()):
            self.d.notes.append(
                f"layer {base.index}'s texture transform leaves float32 between keys: not animated"
            )
            return
        # the textureInfo carries the frame-0 transform (``{}`` when it is the identity);
        # an animated property left at its default there is not written (three.js would
        # take a written ``rotation`` for a static one)
        outputs = [
            (
                np.ascontiguousarray(values, dtype=np.float32),
                gl.SCALAR if values.ndim == 1 else gl.VEC2,
                gl.AnimationChannelTarget(
                    path="pointer", extensions={POINTER: {"pointer": f"{BASE_TEXTURE}/{name}"}}
                ),
            )
            for name, values in keys.items()
        ]
        channels, samplers = self._channels(self.time_accessor(times), outputs)
        self.d.extension(POINTER)
        self.d.doc.animations.append(
            gl.Animation(name=f"layer{base.index}", channels=channels, samplers=samplers)
        )
