"""Sequencing on planned legs: a wall between views where the straight-line order is slow.

The cell is a joint-space double: the KR 16-2's limits and one box (a wall) across the
straight segments of two of the six possible legs between home and three views. The
straight-line GTSP (exact on three views) takes both blocked legs; each needs an RRT-Connect
detour. Oracle: every one of the three closed tours planned and time-parameterised leg by leg,
independently of ``plan_motion`` (``plan_transition`` with the same per-leg seed, and
``time_parameterise``); the collision-aware order must be the fastest of them in real motion.
"""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from api_schemas.motion import MotionOptionsModel
from planning.motion import densify, edge_seed, plan_motion, plan_transition
from planning.timing import time_parameterise
from tests.planning.kr16_limits import HOME, LIMITS


def _at(d_a1: float, d_a2: float) -> np.ndarray:
    q = HOME.copy()
    q[0] += d_a1
    q[1] += d_a2
    return q


VIEWS = (_at(0.3, 0.25), _at(0.6, 0.0), _at(0.9, 0.25))
WALL_CENTRE = 0.5 * (VIEWS[0] + VIEWS[1])
WALL_HALF = np.array([0.06, 0.06, 9.0, 9.0, 9.0, 9.0])  # spans A3..A6: no way round there


class WallCell:
    robot = SimpleNamespace(limits=LIMITS, home=HOME)

    def is_valid_many(self, qs: np.ndarray) -> np.ndarray:
        qs = np.atleast_2d(qs)
        inside = np.all((qs >= LIMITS.lower) & (qs <= LIMITS.upper), axis=1)
        return inside & ~np.all(np.abs(qs - WALL_CENTRE) < WALL_HALF, axis=1)

    def is_valid(self, q: np.ndarray) -> bool:
        return bool(self.is_valid_many(q)[0])


COVERAGE = SimpleNamespace(viewpoints=tuple(SimpleNamespace(q=q, q_branches=(q,)) for q in VIEWS))


def _oracle_cycle_times(options: MotionOptionsModel) -> dict[tuple[int, ...], float]:
    """Real motion time of every closed tour, each leg planned and timed on its own."""
    cell = WallCell()
    stops = [HOME, *VIEWS]  # 0 = home
    legs: dict[tuple[int, int], float] = {}
    for i, j in itertools.permutations(range(4), 2):
        a, b = stops[i], stops[j]
        ka, kb = a.tobytes(), b.tobytes()
        forward = ka <= kb  # each leg is planned in one direction, as plan_motion does
        key = (ka, kb) if forward else (kb, ka)
        s, g = (a, b) if forward else (b, a)
        path = plan_transition(cell, s, g, options.transition, seed=edge_seed(options.seed, key))
        w = path.waypoints if forward else path.waypoints[::-1]
        legs[(i, j)] = time_parameterise(w, LIMITS, cell=cell).motion_time_s
    return {
        perm: sum(legs[(a, b)] for a, b in itertools.pairwise((0, *perm, 0)))
        for perm in itertools.permutations((1, 2, 3))
    }


def test_the_wall_blocks_two_straight_legs() -> None:
    cell = WallCell()
    stops = [HOME, *VIEWS]
    blocked = {
        (i, j)
        for i, j in itertools.combinations(range(4), 2)
        if not cell.is_valid_many(densify(np.stack([stops[i], stops[j]]), 1e-3)).all()
    }
    assert blocked == {(0, 3), (1, 2)}


@pytest.fixture(scope="module")
def plans():
    options = MotionOptionsModel(seed=3)
    straight = plan_motion(
        COVERAGE, WallCell(), options.model_copy(update={"leg_costs": "straight_line"})
    )
    aware = plan_motion(COVERAGE, WallCell(), options)
    return options, straight, aware


@pytest.mark.slow  # ~6 RRT-Connect plans: 2-3 s idle, up to 15 s on a loaded machine
def test_planned_leg_costs_beat_the_straight_line_order_in_real_motion(plans) -> None:
    options, straight, aware = plans
    assert [leg.path.stats.method for leg in straight.legs].count("rrt_connect") == 2
    assert all(leg.path.stats.method == "straight_line" for leg in aware.legs)
    assert aware.motion_time_s < 0.8 * straight.motion_time_s
    oracle = _oracle_cycle_times(options)
    visited = tuple(v + 1 for v in aware.order)
    assert aware.motion_time_s == pytest.approx(oracle[visited], rel=1e-9)
    assert aware.motion_time_s == pytest.approx(min(oracle.values()), rel=1e-9)
    straight_order = tuple(v + 1 for v in straight.order)
    assert straight.motion_time_s == pytest.approx(oracle[straight_order], rel=1e-9)


@pytest.mark.slow  # shares the fixture above
def test_never_slower_than_nearest_neighbour_and_the_estimate_holds(plans) -> None:
    _, _, aware = plans
    assert aware.motion_time_s <= aware.stats["nearest_neighbour_motion_s"] + 1e-9
    assert 1.0 <= aware.motion_time_s / aware.stats["planned_estimate_s"] <= 1.3
    # the straight-line model misses the detours' cost on the straight-line order only
    assert aware.sequence_cost_s <= aware.stats["planned_estimate_s"] + 1e-9
    assert aware.stats["sequencing_rounds"] >= 2  # the first tour took the blocked legs
