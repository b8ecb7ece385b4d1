"""Timing: jerk-limited, phase-synchronised ruckig trajectories with dwells, sampled for RSI.

Public surface::

    time_parameterise(paths, limits, *, cell=None, dwell=None, options=None) -> Trajectory
    Trajectory  (frozen; segments, duration_s, motion_time_s, dwell_time_s, evaluate, sample)
    sample(trajectory, dt) -> (t, q, qd, qdd)        dt = 0.004 / 0.012 s (KUKA RSI cycles)
    dwell_total_s, dwell_from_frames, Segment, scaled_limits

Options are ``api_schemas.motion.TimingOptionsModel`` and ``DwellModel`` (defaults from the
paper). ruckig is used locally (community edition): never its cloud API, never intermediate
waypoints. Errors raise ``planning.errors.TimingError``.
"""

from planning.timing.dwell import dwell_from_frames, dwell_total_s
from planning.timing.options import ScaledLimits, scaled_limits
from planning.timing.parameterise import time_parameterise, time_polyline, via_velocities
from planning.timing.recheck import as_batch_checker
from planning.timing.segment import Segment, dwell_segment, ruckig_segment
from planning.timing.trajectory import RSI_CYCLES_S, Trajectory, sample

__all__ = [
    "RSI_CYCLES_S",
    "ScaledLimits",
    "Segment",
    "Trajectory",
    "as_batch_checker",
    "dwell_from_frames",
    "dwell_segment",
    "dwell_total_s",
    "ruckig_segment",
    "sample",
    "scaled_limits",
    "time_parameterise",
    "time_polyline",
    "via_velocities",
]
