"""Camera (pinhole, depth band, pixel footprint) and excitation lamp (footprint) models."""

from planning.camera.aim import look_at, roll_about_axis
from planning.camera.camera import Camera
from planning.camera.lamp import Lamp

__all__ = [
    "Camera",
    "Lamp",
    "look_at",
    "roll_about_axis",
]
