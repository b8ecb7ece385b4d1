"""``JointPath``: a collision-free joint-space polyline and how it was found."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

__all__ = ["JointPath", "PathStats", "densify"]


@dataclass(frozen=True)
class PathStats:
    """How a transition was planned. Times in s, lengths in rad (joint-space L2), resolutions
    in m of worst-case tool travel (see ``TransitionOptionsModel``)."""

    method: str  # "straight_line" | "rrt_connect" | "trivial"
    planner: str  # OMPL planner name actually used ("" for the straight line)
    seed: int
    total_s: float
    planning_s: float
    simplify_s: float
    recheck_s: float
    raw_waypoints: int
    raw_length_rad: float
    validity_checks: int
    resolution_m: float
    recheck_resolution_m: float
    attempts: int = 1


@dataclass(frozen=True, eq=False)
class JointPath:
    """Straight joint-space segments between ``waypoints``; every segment re-checked densely.

    Attributes
    ----------
    waypoints : (k, n) float64, rad
        Read-only; ``waypoints[0]`` is the start, ``waypoints[-1]`` the goal.
    stats : PathStats
    """

    waypoints: np.ndarray
    stats: PathStats = field(repr=False)

    def __post_init__(self) -> None:
        w = np.array(self.waypoints, dtype=np.float64, copy=True)
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)

    @property
    def segment_lengths_rad(self) -> np.ndarray:
        """(k - 1,) float64 L2 joint-space length of each segment, rad."""
        return np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)

    @property
    def length_rad(self) -> float:
        return float(self.segment_lengths_rad.sum())

    @property
    def q_start(self) -> np.ndarray:
        return self.waypoints[0]

    @property
    def q_goal(self) -> np.ndarray:
        return self.waypoints[-1]


def densify(waypoints: np.ndarray, step: float, weights: np.ndarray | None = None) -> np.ndarray:
    """Points along the polyline no more than ``step`` apart, waypoints included.

    Parameters
    ----------
    waypoints : (k, n) float64, rad
    step : float
        Largest gap: rad (L2) without weights, else in the weighted L1 metric
        ``sum(weights * |dq|)`` (metres of tool travel with ``tool_metric`` weights).
    weights : (n,) float64 or None

    Returns
    -------
    (m, n) float64, rad
    """
    w = np.asarray(waypoints, dtype=np.float64)
    if len(w) < 2:
        return w.copy()
    parts = []
    for a, b in itertools.pairwise(w):
        gap = np.linalg.norm(b - a) if weights is None else float(np.abs(b - a) @ weights)
        count = max(1, int(np.ceil(gap / step)))
        s = np.arange(count, dtype=np.float64)[:, None] / count
        parts.append(a + s * (b - a))
    parts.append(w[-1:])
    return np.concatenate(parts)
