"""Motion: collision-free joint-space transitions (OMPL RRT-Connect) and the whole motion plan.

Public surface::

    plan_transition(cell, q_start, q_goal, options=None, *, seed=0) -> JointPath
    JointPath (waypoints (k, 6) rad, stats: PathStats)
    plan_motion(coverage_result, cell, options=None, progress=None, *, sequencer=...) -> MotionPlan
    MotionPlan (order, legs, trajectory, cycle_time_s, motion_time_s, dwell_time_s,
                to_schema() / from_schema(model, cell) <-> api_schemas.motion.MotionPlanModel)
    joint_lever_arms(robot) -> (6,) m/rad  (resolutions are metres of worst-case tool travel)

Options are ``api_schemas.motion.MotionOptionsModel`` (with ``TransitionOptionsModel``,
``TimingOptionsModel`` and ``DwellModel``). Trajectory samples are exported by
``planning.export.trajectory``. Errors raise ``planning.errors.MotionError`` with ``which``,
``why`` and ``wall_time_s``.
"""

from planning.motion.legcost import edge_seed
from planning.motion.path import JointPath, PathStats, densify
from planning.motion.plan import Sequencer, plan_motion
from planning.motion.resolution import joint_lever_arms, tcp_metres_per_rad, tool_metric
from planning.motion.result import Leg, LegFailure, MotionPlan
from planning.motion.transition import motion_error, plan_transition

__all__ = [
    "JointPath",
    "Leg",
    "LegFailure",
    "MotionPlan",
    "PathStats",
    "Sequencer",
    "densify",
    "edge_seed",
    "joint_lever_arms",
    "motion_error",
    "plan_motion",
    "plan_transition",
    "tcp_metres_per_rad",
    "tool_metric",
]
