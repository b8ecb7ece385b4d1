"""Leg costs the motion stage measures: the visiting order chosen on planned legs.

The GTSP's estimate of a leg is the straight joint segment's rest-to-rest bound; a leg whose
straight segment collides takes a detour that RRT-Connect plans, up to ~3x that estimate
(issue 25). So the order is found lazily, as Lazy PRM finds paths: solve the GTSP, plan the
legs of its tour (the straight segment when it is free, else RRT-Connect), write their
collision-aware estimates (the sum of the rest-to-rest bounds over the planned polyline) into
the GTSP's leg times and solve again, until a tour is made only of planned legs or the round
budget ends. Of the rounds' tours (the first is the straight-line GTSP's own) and the
nearest-neighbour tour of the same views, planned through the same book, the one whose legs,
time-parameterised exactly as the motion stage times them (ruckig), sum to least is kept: the
order is never slower than nearest neighbour's in real motion.

Every leg is planned once per unordered pair of configurations, with a seed derived from the
pair rather than from its place in a tour, so any tour that uses the leg (ours, nearest
neighbour's, the baseline's) gets the same path.
"""

from __future__ import annotations

import itertools
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from api_schemas.motion import DwellModel, MotionOptionsModel
from planning.errors import MotionError, TimingError
from planning.motion.path import JointPath
from planning.motion.transition import motion_error, plan_transition
from planning.motion.turns import shortest_turns
from planning.sequencing import HOME_STOP, SequenceResult, greedy_sequence, joint_travel_time
from planning.timing import (
    Segment,
    Trajectory,
    as_batch_checker,
    dwell_segment,
    dwell_total_s,
    scaled_limits,
    time_polyline,
)

__all__ = ["LegBook", "PlannedOrder", "edge_seed", "planned_order"]

# Estimate of a leg no path was found for: far above any tour, so the GTSP avoids it.
FAILED_LEG_S = 1e4
# GTSP rounds of the lazy loop: on `demo --quick` seeds 0-9 a tour of only planned legs came
# within 3-7 rounds; each round costs one GTSP solve and the new legs' planning and timing.
MAX_ROUNDS = 5


def edge_seed(seed: int, key: tuple[bytes, bytes]) -> int:
    """OMPL seed of the leg between two configurations: the plan's seed plus a digest of the
    pair (reproducible, and the same whichever tour plans the leg)."""
    return (seed + zlib.crc32(key[0] + key[1])) % 2**31


@dataclass
class LegBook:
    """Planned legs and their times, computed once per pair of configurations."""

    cell: Any
    options: MotionOptionsModel
    _paths: dict[tuple[bytes, bytes], JointPath | MotionError] = field(default_factory=dict)
    _timed: dict[bytes, list[Segment]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.limits = scaled_limits(self.cell.robot.limits, self.options.timing.speed_override)
        self._checker = as_batch_checker(self.cell)

    @property
    def planned(self) -> int:
        """Legs planned so far (unordered pairs)."""
        return len(self._paths)

    def path(self, qa: np.ndarray, qb: np.ndarray, which: str) -> JointPath:
        """The collision-free path qa -> qb (planned on first use); MotionError if none."""
        ka, kb = qa.tobytes(), qb.tobytes()
        flip = kb < ka
        key = (kb, ka) if flip else (ka, kb)
        hit = self._paths.get(key)
        if hit is None:
            start, goal = (qb, qa) if flip else (qa, qb)
            try:
                hit = plan_transition(
                    self.cell,
                    start,
                    goal,
                    self.options.transition,
                    seed=edge_seed(self.options.seed, key),
                    which=which,
                )
            except MotionError as err:
                hit = err
            self._paths[key] = hit
        if isinstance(hit, MotionError):
            why = getattr(hit, "why", str(hit))
            raise motion_error(which, why, float(getattr(hit, "wall_time_s", 0.0)))
        return JointPath(hit.waypoints[::-1], hit.stats) if flip else hit

    def estimate(self, qa: np.ndarray, qb: np.ndarray) -> float:
        """Sum of the rest-to-rest bounds over the planned polyline, s."""
        try:
            w = self.path(qa, qb, "estimated leg").waypoints
        except MotionError:
            return FAILED_LEG_S
        v, a = self.limits.velocity, self.limits.acceleration
        return float(sum(joint_travel_time(p, q, v, a) for p, q in itertools.pairwise(w)))

    def segments(self, waypoints: np.ndarray) -> list[Segment]:
        """The ruckig segments of a leg, rest to rest, exactly as ``time_parameterise`` times
        them (computed once per polyline)."""
        key = waypoints.tobytes()
        if key not in self._timed:
            self._timed[key] = time_polyline(
                waypoints, self.limits, self._checker, self.options.timing
            )
        return self._timed[key]

    def real(self, qa: np.ndarray, qb: np.ndarray) -> float:
        """The leg's time as the motion stage times it (ruckig, rest to rest), s."""
        try:
            segs = self.segments(self.path(qa, qb, "timed leg").waypoints)
        except (MotionError, TimingError):
            return np.inf
        return float(sum(s.duration_s for s in segs))

    def trajectory(self, paths: Sequence[JointPath], dwell: DwellModel) -> Trajectory:
        """``time_parameterise(paths, limits, cell=cell, dwell=dwell, options=timing)`` from
        the legs timed already: each leg is timed on its own, rest to rest."""
        out: list[Segment] = []
        pause = dwell_total_s(dwell)
        for index, path in enumerate(paths):
            out.extend(replace(s, leg=index) for s in self.segments(path.waypoints))
            if index < len(paths) - 1 and pause > 0.0:
                out.append(replace(dwell_segment(path.waypoints[-1], pause), leg=index))
        if not out:
            out.append(dwell_segment(paths[-1].waypoints[-1], 0.0))
        return Trajectory(tuple(out))


@dataclass(frozen=True)
class PlannedOrder:
    """The kept tour over the sequenced views: ``order`` and ``chosen`` branch per visit."""

    order: list[int]
    chosen: list[int]
    # the kept tour's straight-line estimate (the sequencing model of every order, so that
    # ``MotionPlan.sequence_cost_s`` compares across plans); the collision-aware one is in
    # ``stats["planned_estimate_s"]``
    straight_s: float
    stats: dict[str, float]


def _stops(
    branches: Sequence[Sequence[np.ndarray]], home: np.ndarray, order: list[int], chosen: list[int]
) -> list[tuple[tuple[int, int], np.ndarray]]:
    """(stop, q) of the closed tour home -> visits -> home."""
    visits = [((v, b), np.asarray(branches[v][b])) for v, b in zip(order, chosen, strict=True)]
    return [(HOME_STOP, home), *visits, (HOME_STOP, home)]


def _tour_time(stops: list, leg: Callable[[np.ndarray, np.ndarray], float]) -> float:
    return float(sum(leg(qa, qb) for (_, qa), (_, qb) in itertools.pairwise(stops)))


def _turned(seq: SequenceResult, branches: Sequence[Sequence[np.ndarray]], home, limits):
    order = [int(v) for v in seq.order]
    return order, shortest_turns(order, [int(b) for b in seq.branch_index], branches, home, limits)


def _lazy_gtsp(
    branches: Sequence[Sequence[np.ndarray]],
    home: np.ndarray,
    sequencer: Callable[..., SequenceResult],
    options: MotionOptionsModel,
    book: LegBook,
) -> list[tuple[float, list[int], list[int]]]:
    """(estimate, order, branch per visit) of each round's tour, on planned legs."""
    known: dict[tuple[tuple[int, int], tuple[int, int]], float] = {}
    tours: list[tuple[float, list[int], list[int]]] = []
    while len(tours) < MAX_ROUNDS:
        seq = sequencer(
            branches,
            home,
            book.limits,
            time_limit_s=options.sequencing_time_limit_s,
            seed=options.seed,
            leg_times=dict(known),
        )
        order, chosen = _turned(seq, branches, home, book.limits)
        legs = list(itertools.pairwise(_stops(branches, home, order, chosen)))
        new = [(a, qa, b, qb) for (a, qa), (b, qb) in legs if (a, b) not in known]
        for a, qa, b, qb in new:
            known[(a, b)] = known[(b, a)] = book.estimate(qa, qb)
        tours.append((float(sum(known[(a, b)] for (a, _), (b, _) in legs)), order, chosen))
        if not new:  # every leg of the GTSP's best tour is planned: nothing left to learn
            break
    return tours


def planned_order(
    branches: Sequence[Sequence[np.ndarray]],
    home: np.ndarray,
    sequencer: Callable[..., SequenceResult],
    options: MotionOptionsModel,
    book: LegBook,
) -> PlannedOrder:
    """The lazy GTSP on planned legs, then the faster of it and nearest neighbour (module doc).

    ``sequencer`` is called as ``(branches, home, limits, *, time_limit_s, seed, leg_times)``.
    """
    t0 = time.perf_counter()
    tours = _lazy_gtsp(branches, home, sequencer, options, book)
    nn = greedy_sequence(branches, home, book.limits)
    nn_order, nn_chosen = _turned(nn, branches, home, book.limits)
    nn_stops = _stops(branches, home, nn_order, nn_chosen)
    nn_real = _tour_time(nn_stops, book.real)
    # the estimates are bounds, not the ruckig times: keep the round whose real time is least
    # (the first round is the straight-line GTSP's own tour), then nearest neighbour if faster
    real = [_tour_time(_stops(branches, home, o, c), book.real) for _, o, c in tours]
    k = int(np.argmin(real))
    estimate, order, chosen = tours[k]
    keep_nn = nn_real < real[k]
    if keep_nn:
        order, chosen, estimate = nn_order, nn_chosen, _tour_time(nn_stops, book.estimate)
    v, a = book.limits.velocity, book.limits.acceleration
    kept = _stops(branches, home, order, chosen)
    straight = _tour_time(kept, lambda p, q: joint_travel_time(p, q, v, a))
    stats = {
        "planned_estimate_s": estimate,
        "sequencing_rounds": float(len(tours)),
        "legs_planned": float(book.planned),
        "nearest_neighbour_order": float(keep_nn),
        "nearest_neighbour_motion_s": nn_real,
        "leg_cost_s": time.perf_counter() - t0,
    }
    return PlannedOrder(order, chosen, straight, stats)
