"""Request and response models. No GL, no HTTP."""

from schemas.errors import FieldError, SceneError
from schemas.limits import DEFAULT_LIMITS, Limits
from schemas.scene import Scene, parse_scene, parse_scene_json

__all__ = [
    "DEFAULT_LIMITS",
    "FieldError",
    "Limits",
    "Scene",
    "SceneError",
    "parse_scene",
    "parse_scene_json",
]
