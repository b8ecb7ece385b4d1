"""What the mapping of pixels onto the mesh is worth: per-face mapping uncertainty from the
camera-pose uncertainty of the calibration and registration the cell was built from."""

from planning.mapping.uncertainty import (
    FaceMappingUncertainty,
    mapping_uncertainty,
    pose_uncertainty,
)

__all__ = ["FaceMappingUncertainty", "mapping_uncertainty", "pose_uncertainty"]
