"""Errors of the calibration stage."""

from planning.errors import PlanningError

__all__ = ["CalibrationError"]


class CalibrationError(PlanningError):
    """A calibration cannot be computed from its inputs (too few views, target not found,
    degenerate robot motion, inconsistent pairs)."""
