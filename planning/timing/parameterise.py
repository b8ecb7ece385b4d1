"""``time_parameterise``: joint-space polylines -> a jerk-limited ruckig trajectory with dwells.

Strategy (why it is safe): each polyline segment was checked collision-free as a straight
joint-space line by the motion planner. A ruckig state-to-state segment with phase
synchronisation and rest (or collinear velocities) at both ends stays exactly on that line.
Passing through a via point with a non-zero velocity is faster but makes ruckig fall back to
time synchronisation, which bends the segment off its line; we therefore propose a pass-through
velocity, sample the actual segment, re-check it against the cell and stop (velocity 0) at the
via points whose neighbouring segments fail, until everything passes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from api_schemas.motion import DwellModel, TimingOptionsModel
from planning.errors import TimingError
from planning.timing.dwell import dwell_total_s
from planning.timing.options import LimitsLike, ScaledLimits, scaled_limits
from planning.timing.recheck import BatchChecker, arc_length_subsample, as_batch_checker
from planning.timing.segment import Segment, dwell_segment, ruckig_segment
from planning.timing.trajectory import Trajectory

__all__ = ["time_parameterise", "time_polyline", "via_velocities"]


def _as_waypoints(path: Any) -> np.ndarray:
    w = np.asarray(getattr(path, "waypoints", path), dtype=np.float64)
    if w.ndim != 2 or len(w) < 1 or not np.all(np.isfinite(w)):
        raise TimingError(f"a path must be a finite (k, n) array of joint waypoints, got {w.shape}")
    # drop repeated waypoints: a zero-length segment has no direction to synchronise on
    keep = np.concatenate([[True], np.any(np.abs(np.diff(w, axis=0)) > 1e-12, axis=1)])
    return w[keep]


def via_velocities(
    waypoints: np.ndarray, limits: ScaledLimits, options: TimingOptionsModel
) -> np.ndarray:
    """Proposed pass-through velocities at the waypoints (zero at both ends).

    Along the bisector of the incoming and outgoing unit directions, at
    ``via_speed_fraction`` of the slowest of: the velocity limit along the bisector, and the
    speed from which either adjacent segment could still be braked (sqrt(a L)); scaled by
    (1 + cos(corner)) / 2 so sharper corners are taken slower; zero above
    ``max_corner_angle_rad``.

    Parameters
    ----------
    waypoints : (k, n) float64, rad

    Returns
    -------
    (k, n) float64, rad/s
    """
    k, n = waypoints.shape
    out = np.zeros((k, n))
    if k < 3 or not options.pass_through:
        return out
    d = np.diff(waypoints, axis=0)
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    # path-acceleration limit along each segment direction
    with np.errstate(divide="ignore"):
        acc_along = np.min(limits.acceleration[None, :] / np.abs(u), axis=1)
    for i in range(1, k - 1):
        cos = float(np.clip(u[i - 1] @ u[i], -1.0, 1.0))
        if np.arccos(cos) > options.max_corner_angle_rad:
            continue
        w = u[i - 1] + u[i]
        w /= np.linalg.norm(w)
        with np.errstate(divide="ignore"):
            speed = float(np.min(limits.velocity / np.abs(w)))
        speed = min(
            speed, np.sqrt(acc_along[i - 1] * length[i - 1]), np.sqrt(acc_along[i] * length[i])
        )
        out[i] = options.via_speed_fraction * 0.5 * (1.0 + cos) * speed * w
    return out


def _recheck(seg: Segment, limits: ScaledLimits, checker: BatchChecker | None, step: float) -> bool:
    """Sample ``seg`` finer than ``step`` (rad) and check limits and the cell."""
    peak = float(np.linalg.norm(limits.velocity))
    dt = min(1e-3, 0.5 * step / peak)
    tau = np.linspace(0.0, seg.duration_s, max(2, int(np.ceil(seg.duration_s / dt)) + 1))
    q = seg.evaluate(tau)[0]
    if np.any(q < limits.lower - 1e-9) or np.any(q > limits.upper + 1e-9):
        return False
    if checker is None:
        return False
    return bool(np.all(checker(q[arc_length_subsample(q, step)])))


def time_polyline(
    waypoints: np.ndarray,
    limits: ScaledLimits,
    checker: BatchChecker | None,
    options: TimingOptionsModel,
    leg: int = 0,
) -> list[Segment]:
    """Segments from rest at ``waypoints[0]`` to rest at ``waypoints[-1]`` (see module doc)."""
    k = len(waypoints)
    if k < 2:
        return []
    # without a checker an off-line segment cannot be verified: stop everywhere
    vias = (
        via_velocities(waypoints, limits, options)
        if checker is not None
        else np.zeros_like(waypoints)
    )
    cache: dict[tuple[int, bytes, bytes], Segment] = {}
    for _ in range(k + 1):  # each round stops at least one more via point, or ends
        segments: list[Segment] = []
        failed: list[int] = []
        for i in range(k - 1):
            key = (i, vias[i].tobytes(), vias[i + 1].tobytes())
            seg = cache.get(key)
            if seg is None:
                seg = _segment(waypoints, vias, i, limits, options, leg)
                cache[key] = seg
            if seg.synchronization != "phase" and not _recheck(
                seg, limits, checker, options.recheck_resolution_rad
            ):
                failed.append(i)
            segments.append(seg)
        if not failed:
            return segments
        rest = [i for i in failed if not (vias[i].any() or vias[i + 1].any())]
        if rest:
            raise TimingError(
                f"leg {leg}: rest-to-rest segment {rest[0]} left its straight line and failed the "
                "re-check; the path cannot be timed safely"
            )
        for i in failed:
            vias[i] = 0.0
            vias[i + 1] = 0.0
    raise TimingError(f"leg {leg}: pass-through velocities did not settle")  # pragma: no cover


def _segment(
    w: np.ndarray,
    vias: np.ndarray,
    i: int,
    limits: ScaledLimits,
    options: TimingOptionsModel,
    leg: int,
) -> Segment:
    try:
        seg = ruckig_segment(
            w[i], w[i + 1], vias[i], vias[i + 1], limits, options.line_tolerance_rad
        )
    except TimingError:
        if not (vias[i].any() or vias[i + 1].any()):
            raise
        # ruckig refused the blend (e.g. it would leave the position limits): stop instead
        vias[i] = 0.0
        vias[i + 1] = 0.0
        seg = ruckig_segment(
            w[i], w[i + 1], vias[i], vias[i + 1], limits, options.line_tolerance_rad
        )
    return replace(seg, leg=leg)


def time_parameterise(
    paths: Sequence[Any] | np.ndarray | Any,
    limits: LimitsLike,
    *,
    cell: Any = None,
    dwell: DwellModel | None = None,
    options: TimingOptionsModel | None = None,
) -> Trajectory:
    """Jerk-limited trajectory through one or more legs, stopping (and dwelling) between legs.

    Parameters
    ----------
    paths : (k, n) array, JointPath, or a sequence of them
        Each leg's joint waypoints in rad; consecutive legs must meet (last waypoint of one =
        first of the next). The robot is at rest at the start and end of every leg.
    limits : JointLimits-like
        ``lower``/``upper`` rad, ``velocity`` rad/s, ``acceleration`` rad/s^2, ``jerk`` rad/s^3.
    cell : object with ``is_valid_many``/``is_valid``, a callable, or None
        Re-checks blended segments; without it the robot stops at every via point.
    dwell : DwellModel or None
        Stationary time inserted after every leg but the last (the arrival at each viewpoint
        of a closed tour home -> v1 -> ... -> vn -> home).
    options : TimingOptionsModel

    Returns
    -------
    Trajectory

    Raises
    ------
    TimingError
        Bad input, legs that do not meet, or a segment ruckig cannot time.
    """
    options = options or TimingOptionsModel()
    legs = [paths] if isinstance(paths, np.ndarray) or hasattr(paths, "waypoints") else list(paths)
    if not legs:
        raise TimingError("paths is empty: give at least one (k, n) waypoint array")
    lim = scaled_limits(limits, options.speed_override)
    checker = as_batch_checker(cell)
    segments: list[Segment] = []
    previous_end: np.ndarray | None = None
    for index, path in enumerate(legs):
        w = _as_waypoints(path)
        if w.shape[1] != lim.velocity.size:
            raise TimingError(
                f"leg {index}: waypoints have {w.shape[1]} joints, the limits {lim.velocity.size}"
            )
        if previous_end is not None and np.max(np.abs(w[0] - previous_end)) > 1e-9:
            raise TimingError(f"leg {index} does not start where leg {index - 1} ends")
        segments.extend(time_polyline(w, lim, checker, options, leg=index))
        if dwell is not None and index < len(legs) - 1 and dwell_total_s(dwell) > 0.0:
            segments.append(replace(dwell_segment(w[-1], dwell_total_s(dwell)), leg=index))
        previous_end = w[-1]
    if not segments:
        assert previous_end is not None
        segments.append(dwell_segment(previous_end, 0.0))
    return Trajectory(tuple(segments))
