"""How far along the planned path each RSI answer goes, given what the controller really did.

The plan is sampled once per controller cycle (``grid``, a path parameter ``s`` in cycles:
``s`` grows by 1 per cycle at full speed). The controller applies an answer in the cycle it
arrives and holds its set point (HOLDON) in every cycle without one: a lost packet, a late
answer, a burst. That hold is the controller's and cannot be undone; what the streamer owns
is every set point after it. So the pacer books the controller's set points of the last two
cycles (``S_before``, ``S_last``) from the IPOC gaps and ``Delay`` counts, and picks the next
command ``P(s_last + u)`` on the path, ``u`` in [0, 1] (the path speed), so that

- the step ``P - S_last`` is within ``v_max * cycle`` on every axis, and
- the controller-side second difference ``P - 2 S_last + S_before`` is within
  ``a_max * cycle^2`` (times ``1 + tolerance``),

While running, the command is the plan's own next point; after a hold (the controller
stands: its velocity stepped to zero, which nothing sent can undo) the path speed returns
from rest to 1 under bounds that keep every axis within its acceleration and jerk limits
wherever on the path the set points fall (``_recover``), with positions from the trajectory
itself at the fractional ``s`` (``PlanSampler``: a linear interpolation between cycle samples
would kink the set points). On a stop (or without a sampler) the command is searched for:
of the ``u`` that keep the step and the second difference in their limits, the one closest
to a jerk-limited ramp of the path speed
towards the wanted one (1 while running, 0 on a stop): the path acceleration changes by at
most the jerk limit per cycle and is taken back in time to arrive at the wanted speed without
overshoot. After a hold the controller stands (``S_before = S_last``), so the command
re-accelerates from rest along the path instead of jumping to where a free-running clock
would be; the plan clock never freezes mid-move on our side either. The plan itself keeps
``u = 1`` feasible whenever the controller followed it, and ``u = u_last`` keeps every
reachable state feasible, so the search never runs dry on a sound plan (``capped`` counts the
cycles it would, when the least violating command is sent).
"""

from __future__ import annotations

import numpy as np

from planning.robot import JointLimits
from service.robot.plan_sampler import PlanSampler

__all__ = ["PathPacer"]

_SPREAD = np.linspace(-2.0, 2.0, 41)  # candidate speed changes, in units of the largest one
_REST_AHEAD = 4  # cycles the plan must stand still ahead to count as a dwell
_MARGIN = 0.9  # of the acceleration and jerk limits used by the recovery
_TRACK = 0.8  # the recovery's path acceleration, of the largest allowed
_EXIT = 0.04  # the recovery ends once the remaining jump is this share of jerk x cycle


class PathPacer:
    """The controller's recent set points and the next command on the path.

    Parameters
    ----------
    grid : (m, n) float64
        The plan sampled every cycle, rad (row 0 = where the controller starts).
    limits : JointLimits
    dt : float
        Controller cycle, s.
    tolerance : float
        Relative slack on the acceleration bound (sampling round-off of the plan).
    """

    def __init__(
        self, grid: np.ndarray, limits: JointLimits, dt: float, tolerance: float,
        sampler: PlanSampler | None = None,
    ) -> None:  # fmt: skip
        self.grid = np.asarray(grid, dtype=np.float64)
        self.dt = float(dt)
        self._sampler = sampler
        self._V = np.asarray(limits.velocity, dtype=np.float64)
        self._A = np.asarray(limits.acceleration, dtype=np.float64)
        self._J = np.asarray(limits.jerk, dtype=np.float64)
        # the plan stands still from sample i over the next cycles (a dwell, the end)
        same = np.all(self.grid[1:] == self.grid[:-1], axis=1)
        rest = np.ones(len(self.grid), dtype=bool)
        for k in range(_REST_AHEAD):
            rest[: max(len(same) - k, 0)] &= same[k:]
        self._rest = rest
        self.recovering = False
        self.u = self._u_next = 1.0  # recovery: path speed (plan s per s) and its rate, 1/s
        self.w = self._w_next = 0.0
        self.last = len(self.grid) - 1
        self._i_max = max(self.last - 1, 0)
        self._v = np.asarray(limits.velocity) * dt * (1.0 + 1e-9)
        self._a = np.asarray(limits.acceleration) * dt * dt * (1.0 + tolerance)
        self._inv_v, self._inv_a = 1.0 / self._v, 1.0 / self._a
        q0 = self.grid[0]
        self._j = np.asarray(limits.jerk) * dt**3
        self.S_last, self.S_before = q0.copy(), q0.copy()
        self.s_last = self.s_before = self.s_before2 = 0.0
        self.cmd, self.s = q0.copy(), 0.0  # the answer sent last (pending)
        self.capped = False

    def at(self, s: np.ndarray) -> np.ndarray:
        """(k, n) path points at parameters ``s`` (k,) (linear between cycle samples)."""
        s = np.minimum(np.maximum(np.asarray(s, dtype=np.float64), 0.0), float(self.last))
        i = np.minimum(s.astype(np.int64), self._i_max)
        f = (s - i)[:, None]
        a = self.grid[i]
        return a + f * (self.grid[np.minimum(i + 1, self.last)] - a)

    @property
    def speed(self) -> float:
        """Path speed of the controller's last step (cycles of plan per cycle)."""
        return self.s_last - self.s_before

    def book(self, applied: bool, held: int) -> None:
        """What the controller did since the last answer: ``applied`` it (or not), then stood
        still for ``held`` cycles without a packet reaching us."""
        if applied:
            self.S_before, self.S_last = self.S_last, self.cmd
            self.s_before2, self.s_before, self.s_last = self.s_before, self.s_last, self.s
            self.u, self.w = self._u_next, self._w_next
            self.recovering = self.u < 1.0
        if held > 0 or not applied:  # standing: no speed, no acceleration
            self.S_before, self.s_before = self.S_last, self.s_last
            self.s_before2 = self.s_last
            if self._sampler is not None:
                self.recovering, self.u, self.w = True, 0.0, 0.0

    def next(self, wanted: float) -> np.ndarray:
        """The next command: on the path, within the limits, path speed closest to ``wanted``."""
        u_c, s0 = self.speed, self.s_last
        rest = float(self.last) - s0
        i = min(int(s0), self._i_max)
        if wanted >= 1.0 and self._sampler is not None and rest >= 1.0:
            return self._recover() if self.recovering else self._exact(s0 + 1.0, 1.0, 0.0)
        self._u_next, self._w_next = 1.0, 0.0  # (a stop or the end: the search below)
        if wanted >= 1.0 and abs(u_c - 1.0) < 1e-12 and rest >= 1.0:
            # following the plan at full speed: its own next step, already checked against
            # the limits (a shifted linear interpolation keeps the differences in them)
            s1 = s0 + 1.0
            k = min(int(s1), self._i_max)
            a = self.grid[k]
            self.cmd, self.s, self.capped = a + (s1 - k) * (self.grid[k + 1] - a), s1, False
            return self.cmd
        dp = np.abs(self.grid[min(i + 1, self.last)] - self.grid[i]) + 1e-300
        du = min(1.0, float(np.min(self._a / dp)))  # the largest speed change, about
        ramp = self._ramp(wanted, u_c, du, min(1.0, float(np.min(self._j / dp))))
        u = np.empty(len(_SPREAD) + 5)
        u[: len(_SPREAD)] = u_c + du * _SPREAD
        u[len(_SPREAD) :] = (0.0, 1.0, u_c, wanted, ramp)
        np.minimum(np.maximum(u, 0.0, out=u), min(1.0, rest), out=u)
        c = self.at(s0 + u)
        d1 = c - self.S_last
        step = np.abs(d1) * self._inv_v
        acc = np.abs(d1 - (self.S_last - self.S_before)) * self._inv_a
        worst = np.maximum(step.max(axis=1), acc.max(axis=1))
        ok = worst <= 1.0
        self.capped = not bool(ok.any())
        if self.capped:
            j = int(np.argmin(worst))
        else:
            j = int(np.argmin(np.where(ok, np.abs(u - ramp), np.inf)))
        self.cmd, self.s = c[j], float(s0 + u[j])
        return self.cmd

    def _exact(self, s1: float, u: float, w: float) -> np.ndarray:
        """Command the plan's exact position at ``s1`` (the grid where it is a sample)."""
        k = round(s1)
        if abs(s1 - k) < 1e-9:
            self.cmd, s1 = self.grid[min(k, self.last)], float(k)
        else:
            self.cmd = self._sampler.at(s1)  # type: ignore[union-attr]
        self.s, self.capped = min(s1, float(self.last)), False
        self._u_next, self._w_next = u, w
        return self.cmd

    def _recover(self) -> np.ndarray:
        """After a hold: the path speed ``u`` back from rest to 1, jerk-limited on every axis.

        Along the path q(s(t)) the joint velocity is dq u, the acceleration ddq u^2 + dq w
        and the jerk dddq u^3 + 3 ddq u w + dq z (w = du/dt, z = dw/dt; dq, ddq, dddq the
        plan's velocity, acceleration, jerk). With the plan inside the limits V, A, J
        anywhere, ``|w| <= (A - A u^2) / V`` and ``|z| <= (J - J u^3 - 3 A u |w|) / V``
        keep the set points in A and J wherever on the path they fall: no look-ahead into the
        path is needed, only in u, which approaches 1 at a rate that is taken back with it.
        In a dwell (the plan standing over the next cycles) the speed returns at once.
        """
        dt, u, w, s0 = self.dt, self.u, self.w, self.s_last
        if self._rest[min(int(s0), self.last)]:
            return self._exact(float(int(s0) + 1), 1.0, 0.0)  # re-aligned on the grid
        A, V, J = self._A * _MARGIN, self._V, self._J * _MARGIN
        u_ahead = min(1.0, u + max(w, 0.0) * dt)
        w_des = _TRACK * float(np.min(A * (1.0 - u_ahead * u_ahead) / V))
        z_max = max(float(np.min((J * (1.0 - u**3) - 3.0 * A * u * abs(w)) / V)), 0.0)
        z = min(max((w_des - w) / dt, -z_max), z_max)
        ds = u * dt + w * dt * dt / 2.0 + z * dt**3 / 6.0  # plan seconds this cycle
        u1 = min(1.0, u + w * dt + z * dt * dt / 2.0)
        w1 = w + z * dt
        if np.all(V * abs(w1) + 2.0 * self._A * (1.0 - u1) <= _EXIT * self._J * dt):
            u1, w1 = 1.0, 0.0  # close enough: back on the plan's clock
        return self._exact(s0 + ds / dt, u1, w1)

    def _ramp(self, wanted: float, u_c: float, du: float, dj: float) -> float:
        """The next path speed of a jerk-limited ramp from ``u_c`` to ``wanted``: path
        acceleration (per cycle) within ``du``, changed by at most ``dj`` per cycle, and
        taken back so that it reaches zero as the speed reaches ``wanted``."""
        acc = u_c - (self.s_before - self.s_before2)
        gap = wanted - u_c
        if abs(gap) < 1e-12 and abs(acc) <= dj:
            return wanted
        sign = 1.0 if gap > 0 or (gap == 0 and acc < 0) else -1.0
        a = sign * acc  # the path acceleration towards the wanted speed
        still = a * a / (2.0 * dj) + a / 2.0 if a > 0 else 0.0  # gained while taking it back
        a = max(a - dj if still >= abs(gap) else min(a + dj, du), -du)
        return u_c + sign * (min(a, abs(gap)) if a > 0 else a)

    def hold(self) -> np.ndarray:
        """Answer with the controller's own set point (standing still)."""
        self.cmd, self.s = self.S_last.copy(), self.s_last
        return self.cmd
