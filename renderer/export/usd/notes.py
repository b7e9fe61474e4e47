"""The usd's notes (DESIGN §26): ``customData["texgen"]`` on the default prim — how each layer
travels (its primvar, its nodes, its prim), what a viewer will not show, the frames' times
and time codes — as ``extras.texgen`` in the glb. customData holds dictionaries, scalars and
arrays of one type: each layer's own JSON is one string."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from pxr import Usd

if TYPE_CHECKING:
    from schemas.scene import Scene

VIEWER = [
    "one surface texture: only the first layer a viewer can sample drives emissiveColor;"
    " the others are in the file (their nodes, primvars and prims) but not shown",
    "no per-fragment projective divide: a projector travels as its raw (s, t, r, q) per vertex"
    " (primvars:texgen_strq_i) and a camera prim of its frustum",
    "no per-fragment environment lookup: an environment travels as its direction per vertex"
    " (primvars:texgen_dir_i); an equirect one also as a DomeLight (lighting, not a reflection)",
    "view-dependent coordinates (sphere maps, eye-space sources) are baked for frame 0's camera",
    "UsdUVTexture has no filter setting: the viewer chooses its own",
    "textures travel as 8-bit sRGB PNG: a high-dynamic-range one is clipped to [0, 1]",
]


@dataclass
class Notes:
    """What the writer says about the file as it writes it."""

    notes: list[str] = field(default_factory=list)
    layers: dict[str, dict[str, Any]] = field(default_factory=dict)

    def layer(self, i: int, layer_json: dict[str, Any], **travels: Any) -> None:
        entry = {"index": i, "effect": layer_json["effect"], "layer": json.dumps(layer_json)}
        entry.update({k: v for k, v in travels.items() if v is not None and v != []})
        self.layers[f"layer{i}"] = entry

    def write(
        self,
        root: Usd.Prim,
        scene: Scene,
        codes: list[float],
        codes_are_times: bool,
        emissive: int | None,
        exact: bool,
        why: str | None,
    ) -> None:
        doc: dict[str, Any] = {
            "frames": len(codes),
            "times": [float(t) for t in scene.times()],
            "time_codes": codes,
            "time_codes_are": "time × timeCodesPerSecond"
            if codes_are_times
            else "the frame index (the frame times do not increase)",
            "output": {"width": scene.output.width, "height": scene.output.height},
            "base_color": [float(c) for c in scene.base_color],
            "layers": self.layers,
            "emissive_layer": -1 if emissive is None else emissive,
            "exact_colour": exact,
            "viewer_will_not_show": VIEWER,
        }
        if why:
            doc["why_not_exact"] = why
        if self.notes:
            doc["notes"] = self.notes
        root.SetCustomDataByKey("texgen", doc)
