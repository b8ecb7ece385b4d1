"""``Camera`` <-> ``api_schemas.coverage.CameraModel`` (the camera's one conversion pair)."""

from __future__ import annotations

import dataclasses

from api_schemas.coverage import CameraModel
from planning.camera.camera import Camera

__all__ = ["camera_from_schema", "camera_to_schema"]


def camera_from_schema(model: CameraModel) -> Camera:
    """The ``Camera`` of a ``CameraModel`` (the same fields, SI units)."""
    return Camera(**model.model_dump())


def camera_to_schema(camera: Camera) -> CameraModel:
    return CameraModel(**dataclasses.asdict(camera))
