"""Request and response models. No GL, no HTTP."""

from schemas.errors import FieldError, SceneError
from schemas.limits import DEFAULT_LIMITS, Limits
from schemas.scene import (
    Scene,
    canonical,
    parse_scene,
    parse_scene_json,
    render_canonical,
    scene_json_schema,
)

__all__ = [
    "DEFAULT_LIMITS",
    "FieldError",
    "Limits",
    "Scene",
    "SceneError",
    "canonical",
    "parse_scene",
    "parse_scene_json",
    "render_canonical",
    "scene_json_schema",
]
