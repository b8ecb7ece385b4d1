"""Viewpoint sequencing (GTSP over IK branches): heuristic vs exact oracle and vs greedy.

(a) small random instances: the heuristic (exact path disabled) against the exact Held–Karp
GTSP; (b) ~40 viewpoints with real KR16 IK branches (random reachable TCP poses, no collision
filter; up to 32 branches each) and with ~8 synthetic branches each: against the
nearest-neighbour baseline measured in the same run; (c) refine_viewpoints on (b)'s KR16 tour
with the coverage check stubbed to True (shows the travel-time head-room inside the tolerances,
not a coverage-preserving result); (d) real motion (planned legs, ruckig-timed) of the
`demo --quick` plans, seeds 0-9: our order on planned leg costs against the straight-line
GTSP order and nearest neighbour on the same views, all through the same motion stage.
"""

from __future__ import annotations

import itertools
import os
import statistics
import time
from types import SimpleNamespace
from typing import Any

import numpy as np

from bench.timing_utils import median_time
from planning.sequencing import (
    SequencingOptions,
    greedy_sequence,
    refine_viewpoints,
    sequence_viewpoints,
    travel_time_matrix,
)

KR16_V = np.deg2rad([156.0, 156.0, 156.0, 330.0, 330.0, 615.0])
SYNTH_LIMITS = SimpleNamespace(velocity=KR16_V, acceleration=2.0 * KR16_V)


def _synthetic(rng: np.random.Generator, n: int, max_branches: int, exact: bool = False):
    """IK-like branches: a base configuration plus variants far away in a few joints."""
    branches: list[list[np.ndarray]] = []
    for _ in range(n):
        base = rng.uniform(-2.0, 2.0, 6)
        br = [base]
        count = max_branches if exact else int(rng.integers(1, max_branches + 1))
        for _ in range(count - 1):
            q = base.copy()
            q[rng.integers(0, 6)] += rng.choice([-1.0, 1.0]) * rng.uniform(1.0, 3.0)
            q[3] += rng.normal(0.0, 1.0)
            br.append(q)
        branches.append(br)
    return branches, rng.uniform(-0.5, 0.5, 6)


ORTOOLS_SECONDS = 5.0


def _ortools_gtsp(br: list[list[np.ndarray]], home: np.ndarray, lim: Any) -> float:
    """OR-Tools routing with one disjunction per viewpoint (visit exactly one branch), GLS."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    configs = np.array([home] + [q for b in br for q in b])
    T = travel_time_matrix(configs, None, lim.velocity, lim.acceleration)
    manager = pywrapcp.RoutingIndexManager(len(configs), 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    cb = routing.RegisterTransitMatrix(np.rint(T * 1e6).astype(np.int64).tolist())  # us
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    start = 1
    for b in br:
        routing.AddDisjunction(
            [manager.NodeToIndex(i) for i in range(start, start + len(b))], 10**12, 1
        )
        start += len(b)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(ORTOOLS_SECONDS * 1000))
    sol = routing.SolveWithParameters(params)
    idx, seq = routing.Start(0), []
    while not routing.IsEnd(idx):
        seq.append(manager.IndexToNode(idx))
        idx = sol.Value(routing.NextVar(idx))
    if len(seq) != len(br) + 1:
        return float("nan")  # a viewpoint was dropped despite the penalty
    full = [*seq, 0]
    return float(sum(T[a, b] for a, b in itertools.pairwise(full)))


def _small_vs_exact() -> str:
    rng = np.random.default_rng(11)
    heur = SequencingOptions(exact_max_work=0)
    rows = []
    for n, b in ((6, 4), (8, 4), (10, 3)):
        ratios, th, te = [], [], []
        for _ in range(8):
            br, home = _synthetic(rng, n, b)
            exact = sequence_viewpoints(br, home, SYNTH_LIMITS, options=SequencingOptions(1e12))
            h = sequence_viewpoints(br, home, SYNTH_LIMITS, options=heur)
            ratios.append(h.cost_s / exact.cost_s)
            th.append(h.wall_time_s)
            te.append(exact.wall_time_s)
        rows.append(
            f"| {n} x <={b} | 8 | {statistics.mean(ratios):.4f} | {max(ratios):.4f} | "
            f"{sum(r < 1 + 1e-9 for r in ratios)}/8 | {statistics.median(th) * 1e3:.0f} ms | "
            f"{statistics.median(te) * 1e3:.0f} ms |"
        )
    return (
        "### (a) heuristic / exact Held–Karp GTSP, small random instances\n\n"
        "| viewpoints x branches | instances | mean ratio | max ratio | optimal | heuristic time | exact time |\n"
        "|---|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n"
    )


def _kr16_instance(n: int, seed: int):
    from planning.robot import load_robot

    robot = load_robot("kr16_2")
    rng = np.random.default_rng(seed)
    branches: list[list[np.ndarray]] = []
    poses: list[np.ndarray] = []
    while len(branches) < n:
        q = rng.uniform(0.6 * robot.limits.lower, 0.6 * robot.limits.upper)
        T = robot.tcp(q)
        sols = robot.ik(T)
        if sols:
            branches.append(sols)
            poses.append(T)
    return robot, branches, poses


def _vs_greedy() -> tuple[str, Any]:
    rows = []
    kr = None
    cases: list[tuple[str, tuple[list[list[np.ndarray]], np.ndarray, Any]]] = []
    try:
        for seed in range(3):
            robot, br, poses = _kr16_instance(40, seed)
            cases.append((f"KR16 IK, seed {seed}", (br, robot.home, robot.limits)))
            if seed == 0:
                kr = (robot, br, poses)
    except Exception as exc:  # the robot module is another stage; report rather than fail
        rows.append(f"| KR16 IK | unavailable: {type(exc).__name__} | | | | |")
    rng = np.random.default_rng(5)
    for k in range(3):
        br, home = _synthetic(rng, 40, 8, exact=True)
        cases.append((f"synthetic, #{k}", (br, home, SYNTH_LIMITS)))
    for label, (br, home, lim) in cases:
        res = sequence_viewpoints(br, home, lim, seed=0)
        greedy = greedy_sequence(br, home, lim)

        def solve(br: Any = br, home: Any = home, lim: Any = lim) -> object:
            return sequence_viewpoints(br, home, lim)

        t = median_time(solve, 3, 0)
        nb = statistics.mean(len(b) for b in br)
        ort = _ortools_gtsp(br, home, lim)
        rows.append(
            f"| {label} | 40 x {nb:.1f} | {res.cost_s:.2f} s | {greedy.cost_s:.2f} s | "
            f"{res.cost_s / greedy.cost_s:.3f} | {t:.2f} s | {ort:.2f} s | "
            f"{res.cost_s / ort:.3f} |"
        )
    text = (
        "### (b) heuristic vs nearest-neighbour baseline, 40 viewpoints\n\n"
        "OR-Tools: routing + guided local search, one disjunction per viewpoint, "
        f"{ORTOOLS_SECONDS:.0f} s limit.\n\n"
        "| instance | viewpoints x mean branches | GTSP cost | greedy cost | GTSP / greedy | "
        "solve time (median 3) | OR-Tools cost | GTSP / OR-Tools |\n"
        "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n"
    )
    return text, kr


def _refine(kr) -> str:
    if kr is None:
        return ""
    robot, br, poses = kr
    seq = sequence_viewpoints(br, robot.home, robot.limits, seed=0)
    targets = np.array([T[:3, 3] + 0.5 * T[:3, 2] for T in poses])  # 0.5 m in front
    res = refine_viewpoints(
        poses,
        targets,
        seq,
        robot.home,
        robot.limits,
        ik=robot.ik,
        keeps_coverage=lambda i, pose: True,
    )
    return (
        "### (c) refine_viewpoints on the KR16 tour (coverage check stubbed True)\n\n"
        "| viewpoints | before | after | ratio | moved | IK calls | time |\n|---|---|---|---|---|---|---|\n"
        f"| 40 | {res.cost_before_s:.2f} s | {res.cost_after_s:.2f} s | "
        f"{res.cost_after_s / res.cost_before_s:.3f} | {len(res.moved)} | {res.ik_calls} | "
        f"{res.wall_time_s:.1f} s |\n"
    )


def _real_motion_row(seed: int) -> tuple[str, float, float]:
    from planning.camera import Camera
    from planning.cell import build_cell
    from planning.coverage import plan_coverage
    from planning.motion import plan_motion
    from planning.parts import bicycle_frame
    from planning.robot import load_robot
    from service.virtual.demo.virtual import quick_plan_options

    opts = quick_plan_options()
    part = bicycle_frame(seed=seed)
    cell = build_cell(load_robot("kr16_2"), part)
    cov = plan_coverage(part, cell, Camera.from_schema(opts.coverage.camera), opts.coverage)
    t0 = time.perf_counter()
    ours = plan_motion(cov, cell, opts.motion)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    straight = plan_motion(cov, cell, opts.motion.model_copy(update={"leg_costs": "straight_line"}))
    t_straight = time.perf_counter() - t0
    nn = ours.stats["nearest_neighbour_motion_s"]  # the same motion stage's NN plan
    real, est = ours.motion_time_s, ours.stats["planned_estimate_s"]
    row = (
        f"| {seed} | {len(cov.viewpoints)} | {real:.2f} | {real / est:.3f} | "
        f"{straight.motion_time_s:.2f} | {straight.motion_time_s / straight.sequence_cost_s:.3f} | "
        f"{nn:.2f} | {real / nn:.3f} | {straight.motion_time_s / nn:.3f} | "
        f"{ours.stats['sequencing_rounds']:.0f} | {ours.stats['nearest_neighbour_order']:.0f} | "
        f"{len(ours.failures)} | {t_ours:.1f} s | {t_straight:.1f} s |"
    )
    return row, real / nn, real / est


def _real_motion(seeds: range = range(10)) -> str:
    rows, vs_nn, vs_est = [], [], []
    for seed in seeds:
        row, a, b = _real_motion_row(seed)
        rows.append(row)
        vs_nn.append(a)
        vs_est.append(b)
    return (
        "### (d) real motion of the `demo --quick` plans (12 views), ours vs nearest neighbour\n\n"
        "Every order planned (straight segment or RRT-Connect) and timed (ruckig) by the same "
        'motion stage; ours = GTSP on planned leg costs (`leg_costs="planned"`), straight = '
        "the GTSP on straight-line estimates, NN = nearest neighbour. Estimates are the "
        f"sequencing's own: ours on planned legs, straight on straight segments. Load average at the end: {os.getloadavg()[0]:.1f}.\n\n"
        "| seed | views | ours real s | ours real / est | straight real s | straight real / est | "
        "NN real s | ours / NN | straight / NN | rounds | NN kept | skipped | ours motion "
        "planning | straight motion planning |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
        + "\n".join(rows)
        + f"\n\nours / NN: max {max(vs_nn):.3f}, mean {statistics.mean(vs_nn):.3f}; "
        f"ours real / estimate: max {max(vs_est):.3f}.\n"
    )


def run() -> str:
    greedy_text, kr = _vs_greedy()
    return (
        "## Viewpoint sequencing (GTSP in joint space)\n\n"
        "Cost = sum of rest-to-rest joint travel-time lower bounds (s).\n\n"
        + _small_vs_exact()
        + "\n"
        + greedy_text
        + "\n"
        + _refine(kr)
        + "\n"
        + _real_motion()
    )
