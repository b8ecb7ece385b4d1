"""``plan_motion``: coverage viewpoints -> ordered, collision-free, timed robot programme."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planning.errors import MotionError
from planning.export.trajectory import trajectory_csv, write_trajectory_csv
from planning.motion.path import JointPath
from planning.motion.plan_options import MotionPlanOptions
from planning.motion.transition import plan_transition
from planning.timing import Trajectory, scaled_limits, time_parameterise

__all__ = ["Leg", "LegFailure", "MotionPlan", "Sequencer", "plan_motion"]

Progress = Callable[[str, float, str], None]
# (branches per viewpoint, home (n,), limits, time_limit_s, seed) -> object with order,
# branch_index, cost_s (G1's SequenceResult)
Sequencer = Callable[..., Any]


@dataclass(frozen=True)
class Leg:
    """A move between two stops; ``from_viewpoint``/``to_viewpoint`` are -1 for home."""

    index: int
    from_viewpoint: int
    to_viewpoint: int
    path: JointPath


@dataclass(frozen=True)
class LegFailure:
    """A viewpoint left out: which transition failed, why and after how long (s)."""

    viewpoint: int
    which: str
    reason: str
    seconds: float


@dataclass(frozen=True, eq=False)
class MotionPlan:
    """The motion stage's result (see ``api_schemas.motion.MotionPlanModel`` for the fields)."""

    order: tuple[int, ...]
    branch_index: tuple[int, ...]
    home: np.ndarray
    viewpoint_q: np.ndarray  # (m, n) rad, one row per visited viewpoint
    legs: tuple[Leg, ...]
    failures: tuple[LegFailure, ...]
    trajectory: Trajectory
    n_viewpoints: int
    sequence_cost_s: float
    options: MotionPlanOptions
    stats: dict[str, float]
    # viewpoints moved by the local path optimisation: original index -> new world_from_camera
    refined_poses: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def cycle_time_s(self) -> float:
        return self.trajectory.duration_s

    @property
    def motion_time_s(self) -> float:
        return self.trajectory.motion_time_s

    @property
    def dwell_time_s(self) -> float:
        return self.trajectory.dwell_time_s

    def sample(self, dt: float = 0.004) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t, q, qd, qdd) every ``dt`` s: 0.004 or 0.012 for KUKA RSI."""
        return self.trajectory.sample(dt)

    def samples_csv(self, dt: float = 0.012) -> str:
        """CSV text ``t_s, q1_rad..qn_rad, qd1_rad_s..qdn_rad_s`` every ``dt`` seconds."""
        return trajectory_csv(self.trajectory, dt)

    def write_csv(self, path: Any, dt: float = 0.012) -> None:
        """Write ``samples_csv(dt)`` to ``path``."""
        write_trajectory_csv(path, self.trajectory, dt)

    def to_schema(self) -> Any:
        """``api_schemas.motion.MotionPlanModel`` (no per-cycle samples; see ``samples_csv``)."""
        from planning.motion.plan_schema import motion_plan_model

        return motion_plan_model(self)


def _branches(viewpoints: Sequence[Any], cell: Any) -> list[list[np.ndarray]]:
    out = []
    for vp in viewpoints:
        qs = [np.asarray(q, dtype=np.float64) for q in getattr(vp, "q_branches", ()) or ()]
        if not qs:
            qs = [np.asarray(vp.q, dtype=np.float64)]
        out.append([q for q in qs if cell.is_valid(q)])
    return out


def _default_sequencer() -> Sequencer:
    import importlib

    # imported late: sequencing is a sibling stage and optional for callers injecting one
    return importlib.import_module("planning.sequencing").sequence_viewpoints  # type: ignore[no-any-return]


def _reach(
    cell: Any,
    current: np.ndarray,
    branches: list[np.ndarray],
    first: int,
    options: MotionPlanOptions,
    leg: int,
    which: str,
) -> tuple[int, JointPath] | str:
    """Plan to branch ``first``, else to the other branches (nearest first); or the reasons."""
    order = [
        first,
        *sorted(
            (b for b in range(len(branches)) if b != first),
            key=lambda b: float(np.max(np.abs(branches[b] - current))),
        ),
    ]
    reasons = []
    for b in order:
        try:
            return b, plan_transition(
                cell, current, branches[b], options.transition_for(leg), which=f"{which} branch {b}"
            )
        except MotionError as err:
            reasons.append(str(err))
    return "; ".join(reasons)


def plan_motion(
    coverage_result: Any,
    cell: Any,
    options: MotionPlanOptions | None = None,
    progress: Progress | None = None,
    *,
    sequencer: Sequencer | None = None,
    keeps_coverage: Callable[[int, np.ndarray], bool] | None = None,
    ik: Callable[[np.ndarray], Sequence[np.ndarray]] | None = None,
) -> MotionPlan:
    """Order the viewpoints, plan each transition and time the whole cycle.

    Parameters
    ----------
    coverage_result : CoverageResult-like
        ``viewpoints``, each with ``q`` (6,) rad and ``q_branches`` (tuple of (6,) rad).
    cell : Cell-like
        ``robot`` (``home`` (6,) rad, ``limits``), ``is_valid``, ``is_valid_many``.
    options : MotionPlanOptions
    progress : callable(stage, fraction, message) or None
    sequencer : callable or None
        GTSP strategy ``(branches, home, limits, *, time_limit_s, seed) -> SequenceResult``;
        defaults to ``planning.sequencing.sequence_viewpoints``.
    keeps_coverage : callable(viewpoint index, pose (4, 4)) -> bool, or None
        Needed when ``options.refine_viewpoints``: True when moving that viewpoint to the pose
        keeps every surface point at its required emissivity.
    ik : callable(pose (4, 4)) -> list of (6,) rad, or None
        Valid branches of a moved pose; defaults to ``robot.ik`` filtered by ``cell.is_valid``.

    Returns
    -------
    MotionPlan

    Raises
    ------
    MotionError
        Home invalid, the way back home cannot be planned, or ``on_failure="raise"`` and a
        viewpoint cannot be reached.
    TimingError
        The trajectory cannot be timed (ruckig rejected a segment).
    """
    options = options or MotionPlanOptions()
    report = progress or (lambda stage, fraction, message: None)
    t0 = time.perf_counter()
    robot = cell.robot
    home = np.asarray(robot.home, dtype=np.float64)
    if not cell.is_valid(home):
        raise MotionError(f"robot.home {np.round(home, 4).tolist()} rad is not valid in the cell")
    viewpoints = list(coverage_result.viewpoints)
    branches = _branches(viewpoints, cell)
    failures = [
        LegFailure(i, f"viewpoint {i}", "no IK branch of the viewpoint is collision-free", 0.0)
        for i, b in enumerate(branches)
        if not b
    ]
    if failures and options.on_failure == "raise":
        raise MotionError(f"{failures[0].which}: {failures[0].reason}")
    report("motion", 0.0, f"sequencing {len(viewpoints) - len(failures)} viewpoints")
    order, chosen, cost, refined = _sequence(
        viewpoints, branches, cell, options, sequencer, keeps_coverage, ik
    )
    t_seq = time.perf_counter() - t0
    walk = _Walk(current=home)
    for step, (vp, b) in enumerate(zip(order, chosen, strict=True)):
        report("motion", 0.05 + 0.85 * step / max(1, len(order)), f"leg {step} -> viewpoint {vp}")
        walk.visit(cell, viewpoints, branches, vp, b, options, failures)
    which = f"leg {len(walk.legs)} ({_name(walk.at)} -> home)"
    path_home = plan_transition(
        cell, walk.current, home, options.transition_for(len(walk.legs)), which=which
    )
    walk.legs.append(Leg(len(walk.legs), walk.at, -1, path_home))
    t_plan = time.perf_counter() - t0 - t_seq
    report("motion", 0.92, "timing the trajectory (ruckig)")
    trajectory = time_parameterise(
        [leg.path for leg in walk.legs],
        robot.limits,
        cell=cell,
        dwell=options.dwell,
        options=options.timing,
    )
    t_time = time.perf_counter() - t0 - t_seq - t_plan
    report("motion", 1.0, f"cycle time {trajectory.duration_s:.1f} s")
    legs = walk.legs
    return MotionPlan(
        order=tuple(walk.visited),
        branch_index=tuple(walk.used),
        home=home.copy(),
        viewpoint_q=np.array(walk.qs).reshape(len(walk.qs), home.size),
        legs=tuple(legs),
        failures=tuple(sorted(failures, key=lambda f: f.viewpoint)),
        trajectory=trajectory,
        n_viewpoints=len(viewpoints),
        sequence_cost_s=cost,
        options=options,
        refined_poses=refined,
        stats={
            "sequencing_s": t_seq,
            "transitions_s": t_plan,
            "timing_s": t_time,
            "total_s": time.perf_counter() - t0,
            "validity_checks": float(sum(leg.path.stats.validity_checks for leg in legs)),
            "rrt_connect_legs": float(sum(leg.path.stats.method == "rrt_connect" for leg in legs)),
        },
    )


def _sequence(
    viewpoints: list[Any],
    branches: list[list[np.ndarray]],
    cell: Any,
    options: MotionPlanOptions,
    sequencer: Sequencer | None,
    keeps_coverage: Callable[[int, np.ndarray], bool] | None,
    ik: Callable[[np.ndarray], Sequence[np.ndarray]] | None,
) -> tuple[list[int], list[int], float, dict[int, np.ndarray]]:
    """(order, branch per visit, estimated cost s, refined poses) over the usable viewpoints."""
    usable = [i for i, b in enumerate(branches) if b]
    if not usable:
        return [], [], 0.0, {}
    robot = cell.robot
    seq = (sequencer or _default_sequencer())(
        [branches[i] for i in usable],
        np.asarray(robot.home, dtype=np.float64),
        scaled_limits(robot.limits, options.timing.speed_override),
        time_limit_s=options.sequencing_time_limit_s,
        seed=options.seed,
    )
    refined: dict[int, np.ndarray] = {}
    if options.refine_viewpoints:
        seq, refined = _refine(seq, viewpoints, usable, branches, cell, keeps_coverage, ik)
    order = [usable[int(k)] for k in seq.order]
    return order, [int(b) for b in seq.branch_index], float(seq.cost_s), refined


@dataclass
class _Walk:
    """The tour being built: legs so far and where the robot stands."""

    current: np.ndarray
    at: int = -1
    legs: list[Leg] = field(default_factory=list)
    visited: list[int] = field(default_factory=list)
    used: list[int] = field(default_factory=list)
    qs: list[np.ndarray] = field(default_factory=list)

    def visit(
        self,
        cell: Any,
        viewpoints: list[Any],
        branches: list[list[np.ndarray]],
        vp: int,
        b: int,
        options: MotionPlanOptions,
        failures: list[LegFailure],
    ) -> None:
        """Plan the leg to viewpoint ``vp`` (branch ``b`` first); record a failure if none."""
        which = f"leg {len(self.legs)} ({_name(self.at)} -> viewpoint {vp})"
        t1 = time.perf_counter()
        reached = _reach(cell, self.current, branches[vp], b, options, len(self.legs), which)
        if isinstance(reached, str):
            if options.on_failure == "raise":
                raise MotionError(reached)
            failures.append(LegFailure(vp, which, reached, time.perf_counter() - t1))
            return
        branch, path = reached
        q = branches[vp][branch]
        self.legs.append(Leg(len(self.legs), self.at, vp, path))
        self.visited.append(vp)
        self.used.append(_branch_number(viewpoints[vp], q, branch))
        self.qs.append(q)
        self.current, self.at = q, vp


def _refine(
    seq: Any,
    viewpoints: list[Any],
    usable: list[int],
    branches: list[list[np.ndarray]],
    cell: Any,
    keeps_coverage: Callable[[int, np.ndarray], bool] | None,
    ik: Callable[[np.ndarray], Sequence[np.ndarray]] | None,
) -> tuple[Any, dict[int, np.ndarray]]:
    """G1's local pose optimisation; updates ``branches`` of moved viewpoints in place."""
    import importlib

    if keeps_coverage is None:
        raise MotionError(
            "MotionPlanOptions.refine_viewpoints = True needs keeps_coverage(viewpoint, pose) "
            "-> bool (the coverage re-check); pass it to plan_motion or turn refinement off"
        )
    robot = cell.robot
    solve_ik = ik or (lambda T: [q for q in robot.ik(T) if cell.is_valid(q)])
    refine = importlib.import_module("planning.sequencing").refine_viewpoints
    result = refine(
        [np.asarray(viewpoints[i].pose, dtype=np.float64) for i in usable],
        np.array([np.asarray(viewpoints[i].target_point, dtype=np.float64) for i in usable]),
        seq,
        np.asarray(robot.home, dtype=np.float64),
        robot.limits,
        ik=solve_ik,
        keeps_coverage=lambda k, pose: bool(keeps_coverage(usable[k], pose)),
        # unmoved viewpoints keep indexing their own (validity-filtered) branch lists
        branches=[branches[i] for i in usable],
    )
    moved = {}
    for k in result.moved:
        branches[usable[k]] = [np.asarray(q, dtype=np.float64) for q in solve_ik(result.poses[k])]
        moved[usable[k]] = np.asarray(result.poses[k], dtype=np.float64)
    return result.sequence, moved


def _name(viewpoint: int) -> str:
    return "home" if viewpoint < 0 else f"viewpoint {viewpoint}"


def _branch_number(viewpoint: Any, q: np.ndarray, fallback: int) -> int:
    """Index of ``q`` in the viewpoint's own ``q_branches`` (invalid ones were filtered out)."""
    for k, qb in enumerate(getattr(viewpoint, "q_branches", ()) or ()):
        if np.array_equal(np.asarray(qb, dtype=np.float64), q):
            return k
    return fallback
