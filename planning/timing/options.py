"""The robot limits after the speed override (options: ``api_schemas.motion.TimingOptionsModel``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planning.errors import TimingError

__all__ = ["LimitsLike", "ScaledLimits", "scaled_limits"]


class LimitsLike(Protocol):
    """What timing needs of ``planning.robot.JointLimits``: (n,) float64 arrays in SI units."""

    @property
    def lower(self) -> np.ndarray: ...  # rad

    @property
    def upper(self) -> np.ndarray: ...  # rad

    @property
    def velocity(self) -> np.ndarray: ...  # rad/s

    @property
    def acceleration(self) -> np.ndarray: ...  # rad/s^2

    @property
    def jerk(self) -> np.ndarray: ...  # rad/s^3


@dataclass(frozen=True)
class ScaledLimits:
    """Joint limits with the speed override applied; (n,) float64 arrays, SI units."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


def scaled_limits(limits: LimitsLike, speed_override: float = 1.0) -> ScaledLimits:
    """Apply a speed override ``o`` as a time scaling: v*o, a*o^2, j*o^3.

    Parameters
    ----------
    limits : JointLimits-like
        ``lower``/``upper`` (n,) rad, ``velocity`` (n,) rad/s, ``acceleration`` (n,) rad/s^2,
        ``jerk`` (n,) rad/s^3, all positive where they are rates.
    speed_override : float
        0 < o <= 1.
    """
    if not 0.0 < speed_override <= 1.0:
        raise TimingError(f"speed_override = {speed_override}: must be in (0, 1]")
    arrays = {}
    for name in ("lower", "upper", "velocity", "acceleration", "jerk"):
        value = np.asarray(getattr(limits, name), dtype=np.float64)
        if value.ndim != 1 or not np.all(np.isfinite(value)):
            raise TimingError(f"limits.{name} must be a finite (n,) array, got {value!r}")
        arrays[name] = value
    for name in ("velocity", "acceleration", "jerk"):
        if np.any(arrays[name] <= 0.0):
            raise TimingError(f"limits.{name} = {arrays[name]}: every entry must be > 0")
    o = float(speed_override)
    return ScaledLimits(
        lower=arrays["lower"],
        upper=arrays["upper"],
        velocity=arrays["velocity"] * o,
        acceleration=arrays["acceleration"] * o**2,
        jerk=arrays["jerk"] * o**3,
    )
