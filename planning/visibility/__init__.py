"""Visibility of surface points from camera poses (embree occlusion rays, emissivity per pair)."""

from planning.visibility.raycast import OcclusionScene
from planning.visibility.visibility import (
    Visibility,
    compute_visibility,
    visibility_matrix,
)

__all__ = [
    "OcclusionScene",
    "Visibility",
    "compute_visibility",
    "visibility_matrix",
]
