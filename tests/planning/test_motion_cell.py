"""Motion and timing in the real demo cell (KR 16-2, thermography tool, bicycle frame).

Oracles: the cell's own collision check at 4x the planner's re-check resolution, and
finite differences of the 4 ms samples against the robot's limits.
"""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.motion import TransitionOptionsModel
from planning.errors import MotionError
from planning.motion import densify, plan_transition, tool_metric
from planning.timing import time_parameterise


@pytest.fixture(scope="module")
def cell(demo_cell):
    return demo_cell  # build_cell(load_robot("kr16_2"), bicycle_frame()), once per worker


def _valid_near(cell, rng: np.random.Generator, centre: np.ndarray, spread: float) -> np.ndarray:
    lim = cell.robot.limits
    while True:
        q = np.clip(centre + rng.uniform(-spread, spread, 6), lim.lower, lim.upper)
        if cell.is_valid(q):
            return q


def _pairs(cell, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    home = np.asarray(cell.robot.home)
    return [
        (_valid_near(cell, rng, home, 1.5), _valid_near(cell, rng, home, 1.5)) for _ in range(n)
    ]


@pytest.mark.slow
def test_transitions_in_the_demo_cell_are_collision_free_when_rechecked_finer(cell) -> None:
    options = TransitionOptionsModel()
    w = tool_metric(cell.robot)
    methods = set()
    for k, (a, b) in enumerate(_pairs(cell, 6, seed=3)):
        path = plan_transition(cell, a, b, options, seed=1, which=f"pair {k}")
        methods.add(path.stats.method)
        dense = densify(path.waypoints, options.recheck_resolution_m / 4, w)
        assert cell.is_valid_many(dense).all(), f"pair {k}: path collides between checks"
    assert "rrt_connect" in methods  # the set contains blocked straight lines


@pytest.mark.slow
def test_timed_transitions_respect_limits_and_stay_valid(cell) -> None:
    lim = cell.robot.limits
    legs = []
    q = np.asarray(cell.robot.home)
    rng = np.random.default_rng(8)
    for k in range(3):
        goal = _valid_near(cell, rng, np.asarray(cell.robot.home), 1.2)
        legs.append(plan_transition(cell, q, goal, seed=k))
        q = goal
    traj = time_parameterise(legs, lim, cell=cell)
    _, qs, _, _ = traj.sample(0.004)
    assert cell.is_valid_many(qs).all()
    for order, bound in ((1, lim.velocity), (2, lim.acceleration), (3, lim.jerk)):
        fd = np.abs(np.diff(qs, n=order, axis=0)) / 0.004**order
        assert np.all(fd <= bound * (1 + 1e-6) + 1e-6)


def test_goal_in_collision_in_the_demo_cell_fails_explicitly(cell) -> None:
    rng = np.random.default_rng(0)
    lim = cell.robot.limits
    while True:
        bad = rng.uniform(lim.lower, lim.upper)
        inside = np.all(bad >= lim.lower) and np.all(bad <= lim.upper)
        if inside and not cell.is_valid(bad):
            break
    with pytest.raises(MotionError, match=r"leg 0: goal configuration invalid \(in collision\)"):
        plan_transition(cell, np.asarray(cell.robot.home), bad, which="leg 0")


@pytest.mark.slow
def test_refined_viewpoints_are_reached_exactly_and_shorten_the_estimate(cell) -> None:
    from types import SimpleNamespace

    from api_schemas.motion import MotionOptionsModel
    from planning.motion import plan_motion

    robot = cell.robot
    rng = np.random.default_rng(4)
    vps = []
    while len(vps) < 4:
        q = _valid_near(cell, rng, np.asarray(robot.home), 0.9)
        T = robot.tcp(q)
        branches = tuple(b for b in robot.ik(T) if cell.is_valid(b))
        vps.append(
            SimpleNamespace(
                pose=T, q=q, q_branches=branches, target_point=T[:3, 3] + 0.5 * T[:3, 2]
            )
        )
    coverage = SimpleNamespace(viewpoints=tuple(vps))
    base = plan_motion(coverage, cell, MotionOptionsModel(sequencing_time_limit_s=1.0))
    refined = plan_motion(
        coverage,
        cell,
        MotionOptionsModel(sequencing_time_limit_s=1.0, refine_viewpoints=True),
        keeps_coverage=lambda i, pose: True,
    )
    assert refined.sequence_cost_s <= base.sequence_cost_s + 1e-9
    for k, vp in enumerate(refined.order):
        pose = refined.refined_poses.get(vp, vps[vp].pose)
        assert np.allclose(robot.tcp(refined.viewpoint_q[k]), pose, atol=1e-6)
    model = refined.to_schema()
    assert model.refined_viewpoints == sorted(refined.refined_poses)
    # with every pose allowed to move within its tolerances, some move and the tour shortens
    assert refined.refined_poses and refined.sequence_cost_s < base.sequence_cost_s
