"""Motion stage: options and result of ``plan_motion`` (sequencing + RRT-Connect + ruckig).

Joint values are radians, rates rad/s, times seconds. The full controller-rate samples are
not part of the JSON result (a 10-minute cycle at 4 ms is 150,000 rows); they are exported
separately as CSV (``thermoplan motion --csv``, ``planning.export.trajectory``).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from api_schemas.common import Frozen, Pose
from api_schemas.lamp import PAPER_PROTOCOL
from api_schemas.provenance import ProvenanceModel
from api_schemas.rules import relation_error

__all__ = [
    "DwellModel",
    "LegFailureModel",
    "LegModel",
    "MotionOptionsModel",
    "MotionPlanModel",
    "SetupMotionModel",
    "SetupsMotionPlanModel",
    "TimingOptionsModel",
    "TransitionOptionsModel",
]


class DwellModel(Frozen):
    """Stationary time at each viewpoint, s (defaults: the paper's measured sequence).

    The paper (Applied Optics 57(18), D123) records 40 cold frames at 40 Hz (1 s) before the
    lamp fires, a 5 s pulse and 20 s of cooling. ``settle_s`` is an optional wait after arrival
    (0: ruckig ends every leg with zero jerk, acceleration and velocity, and the paper reports
    no settling wait).
    """

    cold_frames_s: float = Field(
        default=PAPER_PROTOCOL.cold_s,
        ge=0,
        allow_inf_nan=False,
        description="Cold frames before the pulse, s (40 frames at 40 Hz).",
    )
    pulse_s: float = Field(
        default=PAPER_PROTOCOL.pulse_s, ge=0, allow_inf_nan=False, description="Lamp pulse, s."
    )
    cooling_s: float = Field(
        default=PAPER_PROTOCOL.cooling_s,
        ge=0,
        allow_inf_nan=False,
        description="Recorded cooling after the pulse, s.",
    )
    settle_s: float = Field(
        default=0.0,
        ge=0,
        allow_inf_nan=False,
        description="Extra wait after arrival before the cold frames, s.",
    )


class TransitionOptionsModel(Frozen):
    """RRT-Connect transition planning (``planning.motion.plan_transition``).

    Resolutions are metres of worst-case tool travel: a joint step dq counts as
    ``sum_i r_i |dq_i|`` with the per-joint lever arms r (m/rad) of
    ``planning.motion.joint_lever_arms`` (the farthest tool point from each axis). For the
    KR 16-2 with the thermography tool r = (2.03, 1.78, 1.07, 0.36, 0.36, 0.21) m/rad, so the
    10 mm dense re-check step is 4.9 mrad of A1 alone, or 47 mrad of A6 alone; test doubles
    without kinematics get r = 1 m/rad (resolutions in radians). Why 10 mm: every checked
    configuration keeps the cell's clearance margin (10 mm in the default cell); any
    configuration on a straight segment lies within half a step (5 mm of tool travel) of a
    checked one, so the whole path keeps >= 5 mm from every obstacle.
    """

    # The benchmark target is >= 99 % success within 2 s.
    time_limit_s: float = Field(
        default=2.0, gt=0, description="Budget of one RRT-Connect query, s."
    )
    # 3x coarser than the re-check, which still rejects few planned paths because the
    # clearance margin absorbs what the coarse check misses.
    resolution_m: float = Field(
        default=0.03,
        gt=0,
        description="Motion-validation step while planning (OMPL's longest valid segment), m of "
        "worst-case tool travel.",
    )
    recheck_resolution_m: float = Field(
        default=0.01,
        gt=0,
        description="Step of the dense re-validation of the final path, m of worst-case tool "
        "travel (10 mm = 4.9 mrad of A1, 47 mrad of A6); at most resolution_m.",
    )
    range_m: float | None = Field(
        default=None,
        gt=0,
        description="RRT-Connect extension range in the lever-arm-scaled joint space, m; null = "
        "OMPL default (0.2 x space extent).",
    )
    # A round count, not a wall-time budget, so that the result does not depend on the load.
    simplify_rounds: int = Field(
        default=5, ge=0, description="Rounds of vertex reduction + partial shortcutting."
    )
    # More = shorter paths, slower simplification; 30 is plenty for RRT-Connect's few edges.
    simplify_states: int = Field(
        default=30, ge=2, description="States the raw path is resampled to before shortcutting."
    )
    # Most transitions between nearby viewpoints are free, and a line is the shortest path.
    try_straight_line: bool = Field(
        default=True, description="Check the straight joint-space line before planning."
    )
    retry_on_recheck_failure: bool = Field(
        default=True,
        description="Plan once more at the re-check resolution when the dense re-check fails.",
    )

    @model_validator(mode="after")
    def _recheck_finer(self) -> TransitionOptionsModel:
        if self.recheck_resolution_m > self.resolution_m:
            raise relation_error(
                "unordered",
                f"recheck_resolution_m = {self.recheck_resolution_m} must be <= resolution_m = "
                f"{self.resolution_m}",
            )
        return self


class TimingOptionsModel(Frozen):
    """ruckig time parameterisation (``planning.timing.time_parameterise``)."""

    # Like the KUKA override: the same path run 1/o slower.
    speed_override: float = Field(
        default=1.0,
        gt=0,
        le=1,
        description="Fraction of the robot limits: velocity x o, acceleration x o^2, jerk x o^3.",
    )
    # False stops at every via point: the conservative programme that stays exactly on the
    # checked polyline.
    pass_through: bool = Field(
        default=True, description="Keep moving through via points where the re-check allows."
    )
    # 0.5 leaves room for ruckig to turn the corner without long detours.
    via_speed_fraction: float = Field(
        default=0.5,
        gt=0,
        le=1,
        description="Via-point speed as a fraction of what limits and segment lengths allow.",
    )
    # Turning a ~120 deg corner at speed sweeps far from both checked lines.
    max_corner_angle_rad: float = Field(
        default=2.0,
        ge=0,
        le=math.pi,
        description="Sharper corners (joint-space angle, rad) always stop.",
    )
    # 5 mrad is <= 10 mm of tool travel on the KR 16-2 at its slowest-weighted joints (A1
    # lever arm ~2 m/rad), like TransitionOptionsModel.recheck_resolution_m.
    recheck_resolution_rad: float = Field(
        default=0.005,
        gt=0,
        description="Joint-space step at which blended segments are re-checked, rad.",
    )
    # Phase-synchronised ruckig profiles are straight to rounding (~1e-12).
    line_tolerance_rad: float = Field(
        default=1e-6,
        gt=0,
        description="Deviation below which a segment counts as on its straight line, rad.",
    )


class MotionOptionsModel(Frozen):
    """Every option of the motion stage (``planning.motion.plan_motion``)."""

    # One seed for the GTSP heuristic and OMPL (leg k reseeds OMPL with seed + k).
    seed: int = Field(
        default=0, ge=0, lt=2**31, description="Seed of the sequencing heuristic and of OMPL."
    )
    # G1's heuristic is near-optimal for tens of viewpoints well within 5 s.
    sequencing_time_limit_s: float = Field(
        default=5.0, gt=0, description="Budget of the GTSP sequencing, s."
    )
    # Needs a coverage re-check (the pipeline wires one in); on the demo it gains 0.5 % of
    # the motion time for ~6 s of planning, so it is off until asked for.
    refine_viewpoints: bool = Field(
        default=False, description="Run the local path optimisation of the viewpoints."
    )
    # The straight-line estimate misses the detours collisions force: such legs cost up to
    # 2.7x it (issue 25). "planned" re-solves the GTSP on the legs as planned (lazily, only
    # the legs of candidate tours) and keeps nearest neighbour's order if its real motion is
    # faster (planning.motion.legcost).
    leg_costs: Literal["planned", "straight_line"] = Field(
        default="planned",
        description='Leg cost of the sequencing: "planned" (straight segment if collision-free, '
        "else the RRT-Connect detour; never slower than nearest neighbour in real motion) or "
        '"straight_line" (the joint travel-time estimate only). Not with refine_viewpoints.',
    )
    # The pipeline also plans the nearest-neighbour order's real motion and keeps the faster
    # of the two: never slower than nearest neighbour, whatever sequencer is injected.
    keep_faster_of_nearest_neighbour: bool = Field(
        default=True,
        description="plan_inspection also plans the nearest-neighbour order on the same views "
        "and keeps whichever real motion is faster (not with refine_viewpoints).",
    )
    # "skip": one awkward pose does not lose the whole programme.
    on_failure: Literal["skip", "raise"] = Field(
        default="skip",
        description="A viewpoint no branch of which can be reached: skip it (reported) or fail.",
    )
    transition: TransitionOptionsModel = Field(default=TransitionOptionsModel())
    timing: TimingOptionsModel = Field(default=TimingOptionsModel())
    dwell: DwellModel = Field(default=DwellModel())


class LegModel(Frozen):
    """One collision-free move between two stops (home or viewpoints)."""

    index: int = Field(description="Leg number in the cycle, from 0.")
    from_viewpoint: int = Field(description="Viewpoint index the leg starts at; -1 = home.")
    to_viewpoint: int = Field(description="Viewpoint index the leg ends at; -1 = home.")
    method: str = Field(description='"straight_line", "rrt_connect" or "trivial".')
    waypoints_rad: list[list[float]] = Field(description="Joint waypoints (k x 6), rad.")
    length_rad: float = Field(description="Joint-space L2 length of the polyline, rad.")
    planning_time_s: float = Field(description="Wall time spent planning this leg, s.")
    validity_checks: int = Field(description="Collision/limit checks spent on this leg.")
    duration_s: float = Field(description="Time of the leg's motion, s.")
    segment_durations_s: list[float] = Field(
        description="Duration of each ruckig segment of the leg, s."
    )
    pass_through: list[bool] = Field(
        description="Per interior waypoint: true when the robot passes it without stopping."
    )


class LegFailureModel(Frozen):
    """A viewpoint the robot could not reach (skipped) and why."""

    viewpoint: int = Field(description="Index of the viewpoint in the coverage result.")
    which: str = Field(description="The transition that failed.")
    reason: str = Field(
        description="Why: start/goal invalid, timeout, re-check failed, no valid branch."
    )
    wall_time_s: float = Field(description="Time spent before giving up, s.")


class MotionPlanModel(Frozen):
    """Result of the motion stage: the robot program's order, paths, timing and cycle time."""

    kind: Literal["motion"] = "motion"

    cycle_time_s: float = Field(description="Total cycle time = motion_time_s + dwell_time_s, s.")
    motion_time_s: float = Field(description="Time spent moving, s.")
    dwell_time_s: float = Field(description="Time standing still at the viewpoints, s.")
    dwell: DwellModel = Field(description="Dwell per viewpoint.")
    n_viewpoints: int = Field(description="Viewpoints in the coverage result.")
    order: list[int] = Field(
        description="Visited viewpoint indices in visiting order (home first and last implied)."
    )
    branch_index: list[int] = Field(
        description="IK branch used per visited viewpoint (index into its q_branches; for a refined viewpoint into the IK branches of its refined pose)."
    )
    home_rad: list[float] = Field(description="Home configuration, rad.")
    viewpoint_q_rad: list[list[float]] = Field(
        description="Configuration at each visited viewpoint, rad."
    )
    legs: list[LegModel] = Field(description="home -> first, ..., last -> home.")
    segment_durations_s: list[float] = Field(
        description="Every trajectory segment (moves and dwells) in order, s."
    )
    segment_kinds: list[str] = Field(description='"move" or "dwell" per segment.')
    failures: list[LegFailureModel] = Field(description="Skipped viewpoints.")
    refined_viewpoints: list[int] = Field(
        default=[],
        description="Viewpoints moved by the local path optimisation (refine_viewpoints).",
    )
    refined_poses: list[Pose] = Field(
        default=[],
        description="New world_from_camera of each refined viewpoint (aligned with refined_viewpoints).",
    )
    sequence_cost_s: float = Field(
        description="Travel-time estimate of the tour from the sequencing, s."
    )
    speed_override: float = Field(description="Speed override the trajectory was timed with.")
    sample_periods_s: list[float] = Field(
        description="Controller cycles the trajectory is exported at (KUKA RSI 4 ms / 12 ms), s."
    )
    stats: dict[str, float] = Field(description="Wall times of the sub-stages, s, and counters.")
    options: MotionOptionsModel = Field(description="Options used.")
    provenance: ProvenanceModel | None = Field(
        default=None,
        description="The calibration and registration of the job's cell, with their residuals "
        "(null: the default cell, nothing calibrated).",
    )


class SetupMotionModel(Frozen):
    """The motion of one setup (clamping) of a several-setup coverage result."""

    instruction: str = Field(description="What the operator does before this setup.")
    part_pose: Pose = Field(description="world_from_part of the setup (m).")
    viewpoint_indices: list[int] = Field(
        description="Indices into the coverage result's viewpoints of this setup's views; "
        "the plan's viewpoint numbers (order, failures) index this list."
    )
    plan: MotionPlanModel = Field(description="The setup's motion plan (home to home).")


class SetupsMotionPlanModel(Frozen):
    """Motion of a coverage result with several setups: one plan per setup, in order."""

    kind: Literal["motion_setups"] = "motion_setups"

    cycle_time_s: float = Field(
        description="Sum of the setups' cycle times, s (re-clamping time not included)."
    )
    n_viewpoints: int = Field(description="Viewpoints in the coverage result.")
    skipped: int = Field(description="Viewpoints of every setup the robot could not reach.")
    setups: list[SetupMotionModel] = Field(description="Per setup, its motion plan.")
