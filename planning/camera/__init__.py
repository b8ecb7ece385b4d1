"""Camera (pinhole, depth band, pixel footprint) and excitation lamp (footprint) models."""

from planning.camera.aim import look_at, roll_about_axis
from planning.camera.camera import Camera
from planning.camera.lamp import Lamp
from planning.camera.schema import camera_from_schema, camera_to_schema

__all__ = [
    "Camera",
    "Lamp",
    "camera_from_schema",
    "camera_to_schema",
    "look_at",
    "roll_about_axis",
]
