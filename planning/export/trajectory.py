"""Joint-trajectory samples as CSV: ``t_s, q1_rad..qn_rad, qd1_rad_s..qdn_rad_s``."""

from __future__ import annotations

import numpy as np

from planning.timing import Trajectory

__all__ = ["trajectory_csv"]


def trajectory_csv(trajectory: Trajectory, dt: float = 0.012) -> str:
    """CSV text of ``trajectory`` sampled every ``dt`` s (KUKA RSI: 0.004 or 0.012)."""
    t, q, qd, _ = trajectory.sample(dt)
    n = q.shape[1]
    head = ",".join(
        ["t_s", *(f"q{i + 1}_rad" for i in range(n)), *(f"qd{i + 1}_rad_s" for i in range(n))]
    )
    rows = np.column_stack([t, q, qd])
    body = "\n".join(",".join(f"{x:.9g}" for x in row) for row in rows)
    return head + "\n" + body + "\n"
