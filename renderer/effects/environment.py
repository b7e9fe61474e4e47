"""Environment mapping (DESIGN §12, environment): the reflected view vector (or the normal) in
world space, turned by ``rotate_y_deg``, looked up in an equirect, cube or dual-paraboloid map
(``renderer.envmaps``). View-independent: the camera moves, the environment stays.

Per vertex or per fragment the texgen is the direction; the lookup (atan2, face selection, the
hemisphere) is always per fragment, with gradients taken through the chosen face's or half's
own formula, so no seam shows at the equirect wrap, a cube edge or the paraboloid rim.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from renderer import envmaps, texgen
from renderer import transforms as tf
from renderer.effects.base import F64, Effect, Fragment, GltfCarrier, Mask, Varying
from renderer.env import Env, Surface
from renderer.sampling import Chains, between_levels, mip_chain, sample_level
from renderer.textures import Texture
from schemas.layers import EnvironmentLayer
from schemas.quality import QualityKnobs

Ints = NDArray[np.int64]


@dataclass(frozen=True)
class EnvironmentOptions:
    mapping: str  # equirect | cube | dual_paraboloid
    vector: str  # reflection | normal
    mipmapped: bool = False  # dual_paraboloid: keep off the other half at the level sampled

    @property
    def reflection(self) -> bool:
        return self.vector == "reflection"


@dataclass(frozen=True)
class EnvironmentFragment(Fragment):
    """A fragment that also knows its direction and its face (cube) or half (paraboloid)."""

    direction: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    face: Ints = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def environment_frame(layer: EnvironmentLayer, env: Env) -> tuple[F64, F64, F64]:
    """(to_eye, normal, forward): the centred object position → world position minus the
    eye, turned into the environment's frame (4×4); object normals → the environment's frame
    (3×3); and the camera's forward axis there (the direction where the view vector is none).
    """
    turn = envmaps.rotate_y(layer.rotate_y_deg)
    view = env.view
    world = tf.inverse_affine(view)
    if world is not None:
        eye = world[:3, 3]
    else:  # a view that flattens the world: the point nearest to being its eye
        eye = np.asarray(np.linalg.lstsq(view[:3, :3], -view[:3, 3], rcond=None)[0], np.float64)
    to_eye = np.eye(4)
    to_eye[:3, :3] = turn
    to_eye = to_eye @ tf.translate(-eye) @ env.model_c
    normal = turn @ tf.normal_matrix(env.model)
    forward = envmaps.unit(turn @ -view[2, :3])
    return to_eye, normal, forward


def directions(layer: EnvironmentLayer, env: Env, surface: Surface) -> tuple[F64, Mask]:
    """Unit directions d_env per point, and where the normal is not zero (DESIGN §12:
    ``r = i − 2n(n·i)``, ``i = normalize(p_world − eye)``). A zero normal reflects nothing:
    d = i (``normal``: the camera's forward axis); a point at the eye has i = forward."""
    to_eye, normal, forward = environment_frame(layer, env)
    n, n_ok = texgen.safe_normalize(surface.normal @ normal.T)
    if layer.vector == "normal":
        d = np.where(n_ok[:, None], n, forward)
        return d, n_ok
    i, i_ok = texgen.safe_normalize(texgen.apply(to_eye, surface.position_h)[:, :3])
    i[~i_ok] = forward
    r = i - 2.0 * n * np.einsum("ij,ij->i", n, i)[:, None]
    return envmaps.unit(r, forward), n_ok


class EnvironmentEffect(Effect[EnvironmentLayer, EnvironmentOptions]):
    schema = EnvironmentLayer
    components = ("x", "y", "z", "s", "t", "face")
    export_parts = (("", 3), ("_map", 3))

    def options(self, layer: EnvironmentLayer, knobs: QualityKnobs) -> EnvironmentOptions:
        filt = layer.filter if knobs.filter == "layer" else knobs.filter
        mipmapped = layer.mapping == "dual_paraboloid" and filt == "trilinear"
        return EnvironmentOptions(layer.mapping, layer.vector, mipmapped)

    def inputs(self, options: EnvironmentOptions) -> tuple[Varying, ...]:
        position = (Varying("p", "vec3"),) if options.reflection else ()
        return (Varying("n", "vec3"), *position)

    def outputs(self, options: EnvironmentOptions) -> tuple[Varying, ...]:
        return (Varying("dir", "vec3"), Varying("valid", "float"))

    def sampler(self, options: EnvironmentOptions) -> str:
        return "samplerCube" if options.mapping == "cube" else "sampler2D"

    def address(self, layer: EnvironmentLayer) -> tuple[str, str]:
        return ("repeat", "edge") if layer.mapping == "equirect" else ("edge", "edge")

    def periodic(self, layer: EnvironmentLayer) -> tuple[bool, bool]:
        return (layer.mapping == "equirect", False)  # atan2 wraps s at −Z's antipode

    def view_dependent(self, layer: EnvironmentLayer) -> bool:
        return layer.vector == "reflection"  # the normal's direction ignores the camera

    def uniforms(self, layer: EnvironmentLayer, env: Env, t: float) -> dict[str, F64]:
        to_eye, normal, forward = environment_frame(layer, env)
        u = {"env_normal": normal, "env_forward": forward}
        if layer.vector == "reflection":
            u["env_to_eye"] = to_eye
        return u

    def coords(
        self, layer: EnvironmentLayer, env: Env, surface: Surface, t: float
    ) -> tuple[F64, Mask]:
        """(x, y, z) = d_env and (s_h, t_h, face or half; equirect: s, t, 0)."""
        d, ok = directions(layer, env, surface)
        st, face = envmaps.lookup(layer.mapping, d)
        return np.column_stack([d, st, face.astype(np.float64)]), ok

    def fragment(
        self, layer: EnvironmentLayer, env: Env, surface: Surface, t: float
    ) -> EnvironmentFragment:
        """Drawn everywhere (a zero normal still looks up its fallback direction)."""
        d, _ = directions(layer, env, surface)
        st, face = envmaps.lookup(layer.mapping, d)
        n = len(surface)
        return EnvironmentFragment(st, np.ones(n, dtype=bool), np.ones(n), d, face)

    def texels(
        self,
        layer: EnvironmentLayer,
        texture: Texture,
        fragment: Fragment,
        beside: tuple[Fragment, Fragment] | None,
        chains: Chains,
    ) -> F64:
        """Each mapping sampled as GL samples it: the equirect wrapping in s (its footprint
        measured across the wrap), the paraboloid's halves apart, the cube seamless; the mip
        level from the neighbours' directions mapped by this sample's own face or half."""
        if layer.mapping == "equirect":  # a 2D texture: its s wraps (``periodic``)
            return super().texels(layer, texture, fragment, beside, chains)
        assert isinstance(fragment, EnvironmentFragment)
        key = (layer.texture, layer.mapping)
        levels = chains.get(key)
        if levels is None:
            levels = chains[key] = _face_chains(texture, layer.mapping)
        n = levels[0].shape[-2]  # texels across a face or half
        rho = None
        if beside is not None:
            steps = [_st_on(layer.mapping, b, fragment) - fragment.st for b in beside]
            rho = np.maximum(*(np.linalg.norm(s * n, axis=1) for s in steps))

        def at(level: int, sel: NDArray[np.bool_]) -> F64:
            return _sample_faces(layer, levels[level], fragment, sel)

        if layer.filter != "trilinear" or rho is None:
            return _sample_faces(layer, levels[0], fragment, None)
        return between_levels(rho, len(levels), at)

    def gltf(
        self, layer: EnvironmentLayer, env: Env, coords: F64, times: list[float]
    ) -> GltfCarrier:
        """The direction d_env per vertex (glTF has no environment lookup of its own)."""
        note = f"the direction into the {layer.mapping} map per vertex; core glTF cannot look it up"
        if layer.mapping == "cube":
            note += "; the cube map's image is a 6n × n strip of +X, −X, +Y, −Y, +Z, −Z"
        dome = layer.rotate_y_deg if layer.mapping == "equirect" else None
        return GltfCarrier("attribute", uv=coords[:, :3], attribute="DIR", note=note, dome=dome)


def _face_chains(texture: Texture, mapping: str) -> list[F64]:
    """Mip levels, each (faces, n, n, 4): a cube's six faces, or a paraboloid map's two halves
    (each 2×2 box-averaged on its own, so no level mixes them)."""
    px = texture.pixels.astype(np.float64)
    if mapping == "dual_paraboloid":
        w = px.shape[1] // 2
        faces = [px[:, :w], px[:, w : 2 * w]]
    else:
        faces = list(px)
    chains = [mip_chain(f) for f in faces]
    return [np.stack([c[k] for c in chains]) for k in range(len(chains[0]))]


def _st_on(mapping: str, other: Fragment, centre: EnvironmentFragment) -> F64:
    """The (s_h, t_h) of ``other``'s directions on the centre sample's own face or half."""
    assert isinstance(other, EnvironmentFragment)
    if mapping == "cube":
        return envmaps.cube_st(other.direction, centre.face)[0]
    return envmaps.paraboloid_st(other.direction, centre.face)[0]


def _sample_faces(
    layer: EnvironmentLayer, level: F64, frag: EnvironmentFragment, sel: NDArray[np.bool_] | None
) -> F64:
    d = frag.direction if sel is None else frag.direction[sel]
    if layer.mapping == "cube":
        if layer.filter == "nearest":
            st, face = envmaps.cube_st(d)
            n = level.shape[1]
            i = np.clip(np.floor(st * n).astype(np.int64), 0, n - 1)
            return np.asarray(level[face, i[:, 1], i[:, 0]])
        return envmaps.sample_cube(level, d)
    st, half = envmaps.paraboloid_st(d)
    out = np.zeros((len(d), 4))
    border = np.array(layer.border_color, dtype=np.float64)
    for h in (0, 1):
        on = half == h
        if on.any():
            out[on] = sample_level(level[h], st[on], layer.filter != "nearest", "edge", border)
    return out


EFFECT = EnvironmentEffect()
