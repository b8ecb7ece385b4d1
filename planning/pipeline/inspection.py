"""``plan_inspection``: part -> cell -> coverage -> sequence -> transitions -> timing."""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from api_schemas.coverage import CoverageOptionsModel
from api_schemas.inspection import InspectionOptionsModel, InspectionPlanModel, RefinementModel
from api_schemas.motion import MotionOptionsModel
from planning.camera import Camera
from planning.cell import Cell, build_cell
from planning.coverage import CoverageKeeper, CoverageResult, coverage_keeper, plan_coverage
from planning.motion import MotionPlan, Sequencer, plan_motion
from planning.parts import Part
from planning.robot import load_robot
from planning.robot.limits import JointLimits
from planning.sequencing import (
    LimitsLike,
    SequenceResult,
    greedy_sequence,
    joint_travel_time,
    sequence_viewpoints,
)

__all__ = [
    "InspectionPlan",
    "Refinement",
    "faster_of_nearest_neighbour",
    "nearest_neighbour_sequencer",
    "plan_inspection",
    "stage_progress",
]

Progress = Callable[[str, float, str], None]

# Share of the overall progress bar per stage, from their measured wall times on the demo
# frame with default options (plan_inspection's ``seconds``, 2026-12-16, 2 shared cores):
# coverage 24.7 s, motion 2.9 s (0.896 : 0.104); bench_coverage's 5.0 s coverage against the
# demo's 0.8 s motion plan on an idle machine gives 0.86. Both round to 0.88, so the
# fraction advances at an even rate and the ETA derived from it holds.
_SPANS = {"coverage": (0.0, 0.88), "motion": (0.88, 1.0)}


def stage_progress(progress: Progress | None, stage: str) -> Progress:
    """Map a stage's own 0..1 progress into its span of the whole chain's progress."""
    lo, hi = _SPANS[stage]

    def report(sub: str, fraction: float, message: str) -> None:
        if progress is not None:
            progress(f"{stage}/{sub}", lo + (hi - lo) * min(max(fraction, 0.0), 1.0), message)

    return report


@dataclass(frozen=True)
class Refinement:
    """What the local path optimisation (``MotionOptionsModel.refine_viewpoints``) did.

    Travel times are the sequencing estimate (per-joint trapezoid, max over joints, summed
    over home -> viewpoints -> home) at full speed, for the same visiting order.
    """

    travel_time_before_s: float  # the GTSP tour before the poses were moved
    travel_time_after_s: float  # after refinement (and the branch re-pick)
    moved_viewpoints: tuple[int, ...]  # coverage viewpoint indices whose pose changed
    coverage_checks: int  # keeps_coverage calls
    area_coverage_after: float  # with the moved poses (recomputed emission map)
    mean_emissivity_after: float
    worst_face_ratio: float  # min over seen faces of new best / planned best emissivity
    wall_time_s: float  # wall time of the refinement (inside plan_motion's sequencing)
    coverage_check_wall_time_s: float  # of which in keeps_coverage

    def to_schema(self) -> RefinementModel:
        return RefinementModel(**{k: getattr(self, k) for k in self.__dataclass_fields__})


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class InspectionPlan:
    """The result of the whole planning chain."""

    part_name: str
    cell: Cell
    coverage: CoverageResult
    motion: MotionPlan
    wall_time_s: dict[str, float] = field(default_factory=dict)
    # set when the motion stage refined the viewpoints (coverage keeps the planned poses;
    # motion.refined_poses holds the moved ones)
    refinement: Refinement | None = None

    def to_schema(self) -> InspectionPlanModel:
        return InspectionPlanModel(
            part=self.part_name,
            coverage=self.coverage.to_schema(include_faces=False),
            motion=self.motion.to_schema(),
            wall_time_s=dict(self.wall_time_s),
            refinement=self.refinement.to_schema() if self.refinement else None,
        )


def plan_inspection(
    part: Part,
    *,
    cell: Cell | None = None,
    camera: Camera | None = None,
    options: InspectionOptionsModel | None = None,
    progress: Progress | None = None,
    sequencer: Sequencer = sequence_viewpoints,
) -> InspectionPlan:
    """Plan a complete inspection of ``part``.

    Parameters
    ----------
    part : planning.parts.Part
        The part, mesh in metres in its own frame.
    cell : Cell, optional
        The robot cell holding the part; default: the KR 16-2 with the thermography tool and
        the part on the default fixture (``build_cell(load_robot("kr16_2"), part)``).
    camera : Camera, optional
        Default ``options.coverage.camera``.
    options : InspectionOptionsModel, optional
        Every stage's settings (``coverage``, ``motion``); each stage's defaults otherwise.
    progress : callable(stage, fraction, message), optional
        Overall progress in 0..1; ``stage`` is ``"coverage/<sub>"`` or ``"motion/<sub>"``.
    sequencer : callable
        The GTSP strategy handed to the motion stage (``planning.motion.plan_motion``).
    """
    options = options or InspectionOptionsModel()
    coverage_options, motion_options = options.coverage, options.motion
    camera = camera or Camera.from_schema(coverage_options.camera)
    wall_time_s: dict[str, float] = {}
    t0 = time.perf_counter()
    if cell is None:
        cell = build_cell(load_robot("kr16_2"), part)
    wall_time_s["cell"] = time.perf_counter() - t0

    t = time.perf_counter()
    coverage = plan_coverage(
        part, cell, camera, coverage_options, progress=stage_progress(progress, "coverage")
    )
    wall_time_s["coverage"] = time.perf_counter() - t

    t = time.perf_counter()
    refinement = None
    if motion_options.refine_viewpoints:
        motion, refinement = _motion_refined(
            cell, camera, coverage_options, coverage, motion_options, progress, sequencer
        )
        wall_time_s["refinement"] = refinement.wall_time_s
    else:
        motion = plan_motion(
            coverage,
            cell,
            motion_options,
            progress=stage_progress(progress, "motion"),
            sequencer=sequencer,
        )
        if motion_options.keep_faster_of_nearest_neighbour:
            motion = faster_of_nearest_neighbour(coverage, cell, motion_options, motion)
    wall_time_s["motion"] = time.perf_counter() - t
    wall_time_s["total"] = time.perf_counter() - t0
    return InspectionPlan(part.name, cell, coverage, motion, wall_time_s, refinement)


def nearest_neighbour_sequencer(
    branches: Sequence[Sequence[np.ndarray]],
    home: np.ndarray,
    limits: LimitsLike,
    *,
    time_limit_s: float = 0.0,
    seed: int = 0,
) -> SequenceResult:
    """``plan_motion``'s sequencer interface over ``greedy_sequence`` (nearest neighbour in
    joint travel time; ``time_limit_s`` and ``seed`` are unused: it is deterministic)."""
    del time_limit_s, seed
    return greedy_sequence(branches, home, limits)


def faster_of_nearest_neighbour(
    coverage: CoverageResult, cell: Cell, options: MotionOptionsModel, planned: MotionPlan
) -> MotionPlan:
    """``planned`` or the nearest-neighbour order's plan of the same views, whichever has the
    shorter real motion (fewer skipped views first); ``stats["nearest_neighbour_order"]`` is
    1 when the nearest-neighbour plan was kept and ``stats["nearest_neighbour_motion_s"]``
    its motion time either way.

    The sequencing estimate ignores the detours collisions force; planning both orders'
    legs measures them, so the kept order is never slower than nearest neighbour's. A plan
    whose motion stage compared the two already (``leg_costs="planned"``) is kept as it is.
    """
    if "nearest_neighbour_motion_s" in planned.stats:
        return planned
    nn = plan_motion(coverage, cell, options, sequencer=nearest_neighbour_sequencer)
    key_nn = (len(nn.failures), nn.motion_time_s)
    keep_nn = key_nn < (len(planned.failures), planned.motion_time_s)
    chosen = nn if keep_nn else planned
    stats = {
        **chosen.stats,
        "nearest_neighbour_order": float(keep_nn),
        "nearest_neighbour_motion_s": nn.motion_time_s,
    }
    return dataclasses.replace(chosen, stats=stats)


def _tour_time(home: np.ndarray, qs: np.ndarray, limits: JointLimits) -> float:
    stops = [home, *np.asarray(qs), home]
    v, a = np.asarray(limits.velocity), np.asarray(limits.acceleration)
    return float(sum(joint_travel_time(p, q, v, a) for p, q in itertools.pairwise(stops)))


def _motion_refined(
    cell: Cell,
    camera: Camera,
    coverage_options: CoverageOptionsModel,
    coverage: CoverageResult,
    motion_options: MotionOptionsModel,
    progress: Progress | None,
    sequencer: Sequencer,
) -> tuple[MotionPlan, Refinement]:
    """``plan_motion`` with the coverage re-check wired in, and what the refinement did."""
    keeper: CoverageKeeper = coverage_keeper(coverage, cell, camera, coverage_options)
    robot = cell.robot
    gtsp: dict[str, SequenceResult] = {}
    started: list[float] = []

    def recording(*args: object, **kwargs: object) -> SequenceResult:
        # records the GTSP tour (the "before") and when refinement starts
        seq = sequencer(*args, **kwargs)
        gtsp["result"] = seq
        started.append(time.perf_counter())
        return seq

    planned = [
        (np.asarray(vp.pose), [np.asarray(q) for q in vp.q_branches or (vp.q,) if cell.is_valid(q)])
        for vp in coverage.viewpoints
    ]

    def ik(T: np.ndarray) -> list[np.ndarray]:
        # every IK branch at the TCP that is valid (limits, collisions) in the cell; at an
        # unmoved pose the viewpoint's own valid branches in their order, because plan_motion
        # indexes those lists with the branch numbers the refinement returns for unmoved views
        for pose, own in planned:
            if np.allclose(T, pose, rtol=0.0, atol=1e-12):
                return own
        sols = robot.ik(T)
        if not sols:
            return []
        ok = cell.is_valid_many(np.asarray(sols))
        return [q for q, good in zip(sols, ok, strict=True) if good]

    t = time.perf_counter()
    motion = plan_motion(
        coverage,
        cell,
        motion_options,
        progress=stage_progress(progress, "motion"),
        sequencer=recording,
        keeps_coverage=keeper,
        ik=ik,
    )
    home = np.asarray(robot.home, dtype=np.float64)
    before = _tour_time(home, gtsp["result"].q_sequence, robot.limits) if gtsp else 0.0
    end = t + motion.stats["sequencing_s"]
    now = keeper.current()
    return motion, Refinement(
        travel_time_before_s=before,
        travel_time_after_s=float(motion.sequence_cost_s),
        moved_viewpoints=tuple(sorted(motion.refined_poses)),
        coverage_checks=keeper.checks,
        area_coverage_after=now.area_coverage,
        mean_emissivity_after=now.mean_emissivity,
        worst_face_ratio=now.worst_face_ratio,
        wall_time_s=max(0.0, end - (started[-1] if started else end)),
        coverage_check_wall_time_s=keeper.wall_time_s,
    )
