"""Refuse a trajectory that breaks the robot's limits before anything is sent."""

from __future__ import annotations

import numpy as np

from planning.robot import JointLimits
from service.errors import RobotAdapterError
from service.robot.execution import TrajectoryLike

__all__ = ["check_samples", "cycle_grid"]


def cycle_grid(trajectory: TrajectoryLike, dt: float) -> np.ndarray:
    """(m, n) rad: positions every ``dt`` s from 0 to the end (the last at or after it)."""
    duration = float(trajectory.duration_s)
    count = int(np.ceil(duration / dt - 1e-9)) + 1
    q, _, _, _ = trajectory.evaluate(np.arange(count, dtype=np.float64) * dt)
    return np.ascontiguousarray(q, dtype=np.float64)


def check_samples(q: np.ndarray, limits: JointLimits, dt: float, tolerance: float) -> None:
    """Raise ``RobotAdapterError`` unless the samples ``q`` (m, n) rad stay in every limit.

    Positions within [lower, upper]; first differences / dt within the velocity limit and
    second differences / dt^2 within the acceleration limit (relative slack ``tolerance``).
    These are the set points the controller will see: a trajectory that respects a limit
    continuously gives differences within it (mean-value theorem), so the test is exact.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != limits.n_joints or not np.all(np.isfinite(q)):
        raise RobotAdapterError(
            f"trajectory: expected finite (m, {limits.n_joints}) joint samples, got {q.shape}"
        )
    deg = np.degrees
    for j in range(limits.n_joints):
        lo, hi = float(q[:, j].min()), float(q[:, j].max())
        if lo < limits.lower[j] - 1e-9 or hi > limits.upper[j] + 1e-9:
            raise RobotAdapterError(
                f"trajectory refused: A{j + 1} reaches [{deg(lo):.3f}, {deg(hi):.3f}] deg, "
                f"outside its limits [{deg(limits.lower[j]):.3f}, {deg(limits.upper[j]):.3f}] "
                "deg; nothing was sent"
            )
    if len(q) < 2:
        return
    v = np.abs(np.diff(q, axis=0)).max(axis=0) / dt
    bad = np.flatnonzero(v > limits.velocity * (1.0 + tolerance) + 1e-12)
    if bad.size:
        j = int(bad[0])
        raise RobotAdapterError(
            f"trajectory refused: A{j + 1} moves at {deg(v[j]):.2f} deg/s, above its velocity "
            f"limit {deg(limits.velocity[j]):.2f} deg/s; nothing was sent"
        )
    if len(q) < 3:
        return
    a = np.abs(np.diff(q, n=2, axis=0)).max(axis=0) / (dt * dt)
    bad = np.flatnonzero(a > limits.acceleration * (1.0 + tolerance) + 1e-9)
    if bad.size:
        j = int(bad[0])
        raise RobotAdapterError(
            f"trajectory refused: A{j + 1} accelerates at {deg(a[j]):.1f} deg/s^2, above its "
            f"limit {deg(limits.acceleration[j]):.1f} deg/s^2; nothing was sent"
        )
