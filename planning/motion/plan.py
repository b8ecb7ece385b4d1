"""``plan_motion``: coverage viewpoints -> ordered, collision-free, timed robot programme."""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from api_schemas.motion import MotionOptionsModel
from planning.cell import Cell
from planning.errors import MotionError
from planning.motion.legcost import LegBook, planned_order
from planning.motion.path import JointPath
from planning.motion.result import Leg, LegFailure, MotionPlan
from planning.motion.turns import shortest_turns
from planning.sequencing import SequenceResult, refine_viewpoints, sequence_viewpoints
from planning.timing import scaled_limits

__all__ = ["Sequencer", "ViewpointLike", "ViewpointsLike", "plan_motion"]

Progress = Callable[[str, float, str], None]
# (branches per viewpoint, home (n,), limits, *, time_limit_s, seed[, leg_times]) -> SequenceResult
Sequencer = Callable[..., SequenceResult]


class ViewpointLike(Protocol):
    """What the motion stage reads of a viewpoint (``planning.coverage.Viewpoint``)."""

    @property
    def pose(self) -> np.ndarray: ...  # (4, 4) world_from_camera

    @property
    def q(self) -> np.ndarray: ...  # (n,) rad

    @property
    def q_branches(self) -> tuple[np.ndarray, ...]: ...

    @property
    def target_point(self) -> np.ndarray: ...  # (3,) m


class ViewpointsLike(Protocol):
    """A coverage result (``planning.coverage.CoverageResult``): its viewpoints."""

    @property
    def viewpoints(self) -> Sequence[ViewpointLike]: ...


def _branches(viewpoints: Sequence[ViewpointLike], cell: Cell) -> list[list[np.ndarray]]:
    out = []
    for vp in viewpoints:
        qs = [np.asarray(q, dtype=np.float64) for q in vp.q_branches or ()]
        if not qs:
            qs = [np.asarray(vp.q, dtype=np.float64)]
        out.append([q for q in qs if cell.is_valid(q)])
    return out


def _reach(
    book: LegBook,
    current: np.ndarray,
    branches: list[np.ndarray],
    first: int,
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
            return b, book.path(current, branches[b], f"{which} branch {b}")
        except MotionError as err:
            reasons.append(str(err))
    return "; ".join(reasons)


def plan_motion(
    coverage_result: ViewpointsLike,
    cell: Cell,
    options: MotionOptionsModel | None = None,
    progress: Progress | None = None,
    *,
    sequencer: Sequencer = sequence_viewpoints,
    keeps_coverage: Callable[[int, np.ndarray], bool] | None = None,
    ik: Callable[[np.ndarray], Sequence[np.ndarray]] | None = None,
) -> MotionPlan:
    """Order the viewpoints, plan each transition and time the whole cycle.

    Parameters
    ----------
    coverage_result : CoverageResult (or anything with such ``viewpoints``)
        ``viewpoints``, each with ``q`` (6,) rad and ``q_branches`` (tuple of (6,) rad).
    cell : Cell
        ``robot`` (``home`` (6,) rad, ``limits``), ``is_valid``, ``is_valid_many``.
    options : MotionOptionsModel
    progress : callable(stage, fraction, message) or None
    sequencer : callable
        GTSP strategy ``(branches, home, limits, *, time_limit_s, seed) -> SequenceResult``;
        ``planning.sequencing.sequence_viewpoints`` unless injected. With
        ``options.leg_costs == "planned"`` and a sequencer that takes ``leg_times``, the order
        is re-solved on the legs as planned and kept only if its real motion is no slower
        than nearest neighbour's (``planning.motion.legcost``).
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
    options = options or MotionOptionsModel()
    report = progress or (lambda stage, fraction, message: None)
    t0 = time.perf_counter()
    home = np.asarray(cell.robot.home, dtype=np.float64)
    if not cell.is_valid(home):
        raise MotionError(f"robot.home {np.round(home, 4).tolist()} rad is not valid in the cell")
    viewpoints = list(coverage_result.viewpoints)
    branches = _branches(viewpoints, cell)
    failures = _unreachable(branches)
    if failures and options.on_failure == "raise":
        raise MotionError(f"{failures[0].which}: {failures[0].reason}")
    report("motion", 0.0, f"sequencing {len(viewpoints) - len(failures)} viewpoints")
    book = LegBook(cell, options)
    order, chosen, cost, refined, seq_stats = _sequence(
        viewpoints, branches, book, sequencer, keeps_coverage, ik
    )
    t_seq = time.perf_counter() - t0
    walk = _walk_tour(book, viewpoints, branches, order, chosen, failures, report)
    t_plan = time.perf_counter() - t0 - t_seq
    report("motion", 0.92, "timing the trajectory (ruckig)")
    trajectory = book.trajectory([leg.path for leg in walk.legs], options.dwell)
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
            **seq_stats,
            **_leg_counts(legs),
        },
    )


def _leg_counts(legs: list[Leg]) -> dict[str, float]:
    return {
        "validity_checks": float(sum(leg.path.stats.validity_checks for leg in legs)),
        "rrt_connect_legs": float(sum(leg.path.stats.method == "rrt_connect" for leg in legs)),
    }


def _unreachable(branches: list[list[np.ndarray]]) -> list[LegFailure]:
    return [
        LegFailure(i, f"viewpoint {i}", "no IK branch of the viewpoint is collision-free", 0.0)
        for i, b in enumerate(branches)
        if not b
    ]


def _walk_tour(
    book: LegBook,
    viewpoints: list[ViewpointLike],
    branches: list[list[np.ndarray]],
    order: list[int],
    chosen: list[int],
    failures: list[LegFailure],
    report: Progress,
) -> _Walk:
    """Plan home -> each viewpoint in ``order`` (branch ``chosen``) -> home; a viewpoint that
    cannot be reached is recorded in ``failures`` and skipped. Legs already planned while
    sequencing come from ``book``."""
    home = np.asarray(book.cell.robot.home, dtype=np.float64)
    walk = _Walk(current=home)
    for step, (vp, b) in enumerate(zip(order, chosen, strict=True)):
        report("motion", 0.05 + 0.85 * step / max(1, len(order)), f"leg {step} -> viewpoint {vp}")
        walk.visit(book, viewpoints, branches, vp, b, failures)
    which = f"leg {len(walk.legs)} ({_name(walk.at)} -> home)"
    path_home = book.path(walk.current, home, which)
    walk.legs.append(Leg(len(walk.legs), walk.at, -1, path_home))
    return walk


def _takes_leg_times(sequencer: Sequencer) -> bool:
    try:
        params = inspect.signature(sequencer).parameters
    except (TypeError, ValueError):
        return False
    return "leg_times" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def _sequence(
    viewpoints: list[ViewpointLike],
    branches: list[list[np.ndarray]],
    book: LegBook,
    sequencer: Sequencer,
    keeps_coverage: Callable[[int, np.ndarray], bool] | None,
    ik: Callable[[np.ndarray], Sequence[np.ndarray]] | None,
) -> tuple[list[int], list[int], float, dict[int, np.ndarray], dict[str, float]]:
    """(order, branch per visit, estimated cost s, refined poses, statistics) over the usable
    viewpoints."""
    usable = [i for i, b in enumerate(branches) if b]
    if not usable:
        return [], [], 0.0, {}, {}
    cell, options = book.cell, book.options
    robot = cell.robot
    home = np.asarray(robot.home, dtype=np.float64)
    aware = options.leg_costs == "planned" and not options.refine_viewpoints
    if aware and _takes_leg_times(sequencer):
        kept = planned_order([branches[i] for i in usable], home, sequencer, options, book)
        order = [usable[k] for k in kept.order]
        return order, kept.chosen, kept.straight_s, {}, kept.stats
    seq = sequencer(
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
    limits = scaled_limits(robot.limits, options.timing.speed_override)
    chosen = shortest_turns(order, [int(b) for b in seq.branch_index], branches, robot.home, limits)
    return order, chosen, float(seq.cost_s), refined, {}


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
        book: LegBook,
        viewpoints: list[ViewpointLike],
        branches: list[list[np.ndarray]],
        vp: int,
        b: int,
        failures: list[LegFailure],
    ) -> None:
        """Plan the leg to viewpoint ``vp`` (branch ``b`` first); record a failure if none."""
        which = f"leg {len(self.legs)} ({_name(self.at)} -> viewpoint {vp})"
        t1 = time.perf_counter()
        reached = _reach(book, self.current, branches[vp], b, which)
        if isinstance(reached, str):
            if book.options.on_failure == "raise":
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
    seq: SequenceResult,
    viewpoints: list[ViewpointLike],
    usable: list[int],
    branches: list[list[np.ndarray]],
    cell: Cell,
    keeps_coverage: Callable[[int, np.ndarray], bool] | None,
    ik: Callable[[np.ndarray], Sequence[np.ndarray]] | None,
) -> tuple[SequenceResult, dict[int, np.ndarray]]:
    """G1's local pose optimisation; updates ``branches`` of moved viewpoints in place."""
    if keeps_coverage is None:
        raise MotionError(
            "MotionOptionsModel.refine_viewpoints = True needs keeps_coverage(viewpoint, pose) "
            "-> bool (the coverage re-check); pass it to plan_motion or turn refinement off"
        )
    robot = cell.robot
    solve_ik = ik or (lambda T: [q for q in robot.ik(T) if cell.is_valid(q)])
    result = refine_viewpoints(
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


def _branch_number(viewpoint: ViewpointLike, q: np.ndarray, fallback: int) -> int:
    """Index of ``q`` in the viewpoint's own ``q_branches`` (invalid ones were filtered out)."""
    for k, qb in enumerate(viewpoint.q_branches or ()):
        if np.array_equal(np.asarray(qb, dtype=np.float64), q):
            return k
    return fallback
