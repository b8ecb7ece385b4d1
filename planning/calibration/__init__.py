"""Calibration of the inspection cell's sensors.

- :func:`calibrate_camera` / :func:`calibrate_from_points` / :func:`detect_pattern` — camera
  intrinsics and OpenCV distortion from images of a planar target (checkerboard, circle grid);
  :func:`camera_from_intrinsics` turns the result into a :class:`planning.camera.Camera`.
- :func:`calibrate_hand_eye` — the camera's pose in the flange frame from robot/target pose
  pairs (OpenCV's Tsai, Park, Horaud, Andreff, Daniilidis compared, the best by residual, then
  refined), and the target's pose in the world.
- :func:`pattern_points`, :func:`render_target(s)` — target geometry and synthetic images.
- :func:`mapping_sensitivity` — how a mount or part-pose error moves mapped pixels and the
  per-face thickness (``planning.calibration.sensitivity``).

Errors raise :class:`CalibrationError` (a ``PlanningError``).
"""

from planning.calibration.errors import CalibrationError
from planning.calibration.intrinsics import (
    calibrate_camera,
    calibrate_from_points,
    camera_from_intrinsics,
    detect_pattern,
)
from planning.calibration.target import pattern_points, render_target, render_targets

__all__ = [
    "CalibrationError",
    "calibrate_camera",
    "calibrate_from_points",
    "camera_from_intrinsics",
    "detect_pattern",
    "pattern_points",
    "render_target",
    "render_targets",
]
