"""Calibration of the inspection cell's sensors.

- :func:`calibrate_camera` / :func:`calibrate_from_points` / :func:`detect_pattern` — camera
  intrinsics and OpenCV distortion from images of a planar target (checkerboard, circle grid);
  :func:`camera_from_intrinsics` turns the result into a :class:`planning.camera.Camera`.
- :func:`calibrate_hand_eye` — the camera's pose in the flange frame from robot/target pose
  pairs (OpenCV's Tsai, Park, Horaud, Andreff, Daniilidis compared, the best by residual, then
  refined), and the target's pose in the world.
- :func:`pattern_points`, :func:`render_target(s)` — target geometry and synthetic images.
- :func:`mapping_sensitivity` — how a mount or part-pose error moves mapped pixels on the
  mesh; :func:`face_mapping_uncertainty` / :func:`face_value_uncertainty` — per-face
  first-order bounds of the position and of a mapped value (thickness) for the analysis.

Errors raise :class:`CalibrationError` (a ``PlanningError``).
"""

from planning.calibration.errors import CalibrationError
from planning.calibration.hand_eye import calibrate_hand_eye, hand_eye_residuals, pairs_from_model
from planning.calibration.intrinsics import (
    calibrate_camera,
    calibrate_from_points,
    camera_from_intrinsics,
    detect_pattern,
)
from planning.calibration.sensitivity import (
    MappingSensitivity,
    face_mapping_uncertainty,
    face_value_uncertainty,
    mapping_sensitivity,
)
from planning.calibration.target import pattern_points, render_target, render_targets

__all__ = [
    "CalibrationError",
    "MappingSensitivity",
    "calibrate_camera",
    "calibrate_from_points",
    "calibrate_hand_eye",
    "camera_from_intrinsics",
    "detect_pattern",
    "face_mapping_uncertainty",
    "face_value_uncertainty",
    "hand_eye_residuals",
    "mapping_sensitivity",
    "pairs_from_model",
    "pattern_points",
    "render_target",
    "render_targets",
]
