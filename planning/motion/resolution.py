"""Joint-space check resolution <-> tool displacement: per-joint lever arms of the arm's tip.

A joint step dq moves any point of the tool by at most sum_i r_i |dq_i|, where r_i (m/rad) is
the largest distance of a tool point from axis i over the configurations (rotation by theta
about an axis at distance r moves a point 2 r sin(theta/2) <= r theta; the moves of the joints
add up by the triangle inequality). We take the tool's points as the TCP, the flange and the
corners of every tool collision box, estimate d p / d q_i by central differences of
``robot.fk_many`` (no assumption about Jacobian conventions) and keep the maximum over random
configurations inside the limits. ``tool_metric`` then measures a joint step in metres of
worst-case tool travel, which is how ``TransitionOptionsModel`` states its resolutions.

For the KR 16-2 with the thermography tool the lever arms are about
(2.03, 1.78, 1.07, 0.36, 0.36, 0.21) m/rad (see ``joint_lever_arms``): a 10 mm re-check step is
4.9 mrad of A1 but 47 mrad of A6.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np

__all__ = ["joint_lever_arms", "tcp_metres_per_rad", "tool_metric"]

_CACHE: weakref.WeakKeyDictionary[Any, np.ndarray] = weakref.WeakKeyDictionary()


def _tool_points(robot: Any) -> np.ndarray:
    """(p, 3) points in the flange frame: flange origin, TCP, tool box corners."""
    pts = [np.zeros(3)]
    tool = getattr(robot, "tool", None)
    if tool is not None:
        pts.append(np.asarray(tool.flange_from_tcp, dtype=np.float64)[:3, 3])
        for box in getattr(tool, "boxes", ()):
            T = np.asarray(box.flange_from_box, dtype=np.float64)
            half = 0.5 * np.asarray(box.size, dtype=np.float64)
            signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            pts.extend(list((T[:3, :3] @ (signs * half).T + T[:3, 3:4]).T))
    return np.array(pts)


def joint_lever_arms(robot: Any, n_samples: int = 1000, seed: int = 0) -> np.ndarray:
    """(n,) float64, m/rad: max speed of any tool point per unit speed of each joint.

    Parameters
    ----------
    robot : planning.robot.Robot-like
        ``limits.lower``/``upper`` (n,) rad, ``fk_many(qs) -> (m, 4, 4)`` world_from_flange,
        ``tool`` with ``flange_from_tcp`` and ``boxes``. Objects without ``fk_many`` (test
        doubles) get 1 m/rad for every joint, i.e. resolutions in plain radians.
    """
    if not hasattr(robot, "fk_many"):
        return np.ones(np.asarray(robot.limits.lower).size)
    try:
        cached = _CACHE.get(robot)
    except TypeError:
        cached = None
    if cached is not None and n_samples == 1000 and seed == 0:
        return cached.copy()
    rng = np.random.default_rng(seed)
    lower = np.asarray(robot.limits.lower, dtype=np.float64)
    upper = np.asarray(robot.limits.upper, dtype=np.float64)
    n = lower.size
    qs = rng.uniform(lower, upper, size=(n_samples, n))
    pts = _tool_points(robot)
    h = 1e-5
    arms = np.zeros(n)
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        Tp, Tm = robot.fk_many(qs + e), robot.fk_many(qs - e)
        world = lambda T: T[:, None, :3, :3] @ pts[None, :, :, None]  # noqa: E731
        dp = (world(Tp) - world(Tm))[..., 0] + (Tp[:, None, :3, 3] - Tm[:, None, :3, 3])
        # x 1.05: the sampled maximum misses the worst configuration by ~1 % (5000 vs 1000
        # samples); the margin keeps the bound an upper bound
        arms[i] = 1.05 * float(np.max(np.linalg.norm(dp, axis=-1)) / (2 * h))
    if n_samples == 1000 and seed == 0:
        try:
            _CACHE[robot] = arms.copy()
        except TypeError:
            pass
    return arms


def tool_metric(robot: Any) -> np.ndarray:
    """Weights w (n,) m/rad so that ``sum(w * |dq|)`` bounds the tool's travel in metres."""
    return joint_lever_arms(robot)


def tcp_metres_per_rad(robot: Any, n_samples: int = 2000, seed: int = 0) -> float:
    """Largest ``||d p_tcp / d q||_F`` (m/rad): TCP travel per rad of joint-space L2 step."""
    rng = np.random.default_rng(seed)
    lower = np.asarray(robot.limits.lower, dtype=np.float64)
    upper = np.asarray(robot.limits.upper, dtype=np.float64)
    n = lower.size
    qs = rng.uniform(lower, upper, size=(n_samples, n))
    h = 1e-5
    sq = np.zeros(n_samples)
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        dp = robot.tcp_many(qs + e)[:, :3, 3] - robot.tcp_many(qs - e)[:, :3, 3]
        sq += np.sum((dp / (2 * h)) ** 2, axis=1)
    return float(np.sqrt(sq.max()))
