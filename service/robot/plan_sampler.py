"""The streamed plan at any (fractional) cycle: exact positions for a re-timed set point.

The streamer's path parameter ``s`` counts controller cycles along the approach move (if
any) followed by the plan. On the plan's own clock ``s`` is a whole number and the cycle
grid is exact; after a lost packet the re-timed ``s`` is fractional, and a linear
interpolation between cycle samples would put a kink of up to ``a_max * cycle^2`` into the
set points at every sample it crosses (a jerk far beyond the limit). So positions come from
the trajectory itself: its position, velocity, acceleration and jerk on a grid of a quarter
cycle, computed a chunk of cycles at a time when first needed (one vectorised evaluation
per chunk, no per-cycle evaluation in the receiving loop), expanded to third order from the
nearest sample: exact for piecewise-cubic (jerk-limited) plans except within an eighth of a
cycle of a jerk switch, where the error is below ``|jerk step| (cycle / 8)^3 / 6``.
"""

from __future__ import annotations

import math

import numpy as np

from service.robot.execution import TrajectoryLike

__all__ = ["PlanSampler"]

_SUB = 4  # samples per cycle
_CHUNK = 32  # cycles per evaluation


class PlanSampler:
    """Positions at path parameter ``s`` (cycles) of ``approach`` (if any) then ``plan``.

    Parameters
    ----------
    plan : TrajectoryLike
    dt : float
        Controller cycle, s.
    approach : TrajectoryLike or None
        The move from where the controller stood to the plan's start (ends at rest there).
    shift : int
        Cycles of the approach on the grid (the plan starts at ``s = shift``).
    """

    def __init__(
        self, plan: TrajectoryLike, dt: float, approach: TrajectoryLike | None = None,
        shift: int = 0,
    ) -> None:  # fmt: skip
        self.plan, self.approach, self.dt, self.shift = plan, approach, float(dt), int(shift)
        self._chunks: dict[int, tuple[np.ndarray, ...]] = {}

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, ...]:
        """(q, qd, qdd, qddd) at ``s`` cycles (the approach, then the plan)."""
        out = [
            np.array(o, dtype=np.float64) for o in self.plan.evaluate((s - self.shift) * self.dt)
        ]
        if self.approach is not None and s[0] < self.shift:
            before = s < self.shift
            for o, e in zip(out, self.approach.evaluate(s[before] * self.dt), strict=True):
                o[before] = e
        return tuple(out)

    def _chunk(self, c: int) -> tuple[np.ndarray, ...]:
        got = self._chunks.get(c)
        if got is None:
            if len(self._chunks) > 4:
                self._chunks.clear()
            s = c * _CHUNK + np.arange(_CHUNK * _SUB + 1, dtype=np.float64) / _SUB
            got = self._chunks[c] = self._evaluate(s)
        return got

    def at(self, s: float) -> np.ndarray:
        """(n,) rad: the position at ``s`` cycles (clipped to the start)."""
        s = max(0.0, float(s))
        c = int(s // _CHUNK)
        r = round((s - c * _CHUNK) * _SUB)
        if r > _CHUNK * _SUB:
            c, r = c + 1, r - _CHUNK * _SUB
        q, v, a, j = self._chunk(c)
        tau = (s - c * _CHUNK - r / _SUB) * self.dt
        if math.isclose(tau, 0.0, abs_tol=1e-15):
            return q[r].copy()
        return q[r] + tau * (v[r] + tau * (a[r] / 2.0 + tau * j[r] / 6.0))
