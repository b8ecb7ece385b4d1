"""RRT-Connect transitions in the demo cell: planning time (median, p95), success within 2 s.

Reference measured in the same run: the cost of one raw validity check (``cell.is_valid``),
so the planning time is also given in "validity checks' worth". Two sets of random valid
transitions: start and goal uniform over the whole joint range (the hard case: long moves,
A4/A6 spanning +-350 deg), and viewpoint-like moves (goal within +-0.75 rad per joint of the
start, the size of the legs between neighbouring viewpoints).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from bench.timing_utils import median_time

N_TRANSITIONS = 100
TARGET_MEDIAN_S = 0.050


def _cell():
    from planning.cell import build_cell
    from planning.parts import bicycle_frame
    from planning.robot import load_robot

    return build_cell(load_robot("kr16_2"), bicycle_frame())


def _pairs(cell, rng: np.random.Generator, local: bool) -> list[tuple[np.ndarray, np.ndarray]]:
    lim = cell.robot.limits

    def valid(sample) -> np.ndarray:
        while True:
            q = np.clip(sample(), lim.lower, lim.upper)
            if cell.is_valid(q):
                return q

    pairs = []
    for _ in range(N_TRANSITIONS):
        a = valid(lambda: rng.uniform(lim.lower, lim.upper))
        if local:
            b = valid(lambda a=a: a + rng.uniform(-0.75, 0.75, 6))
        else:
            b = valid(lambda: rng.uniform(lim.lower, lim.upper))
        pairs.append((a, b))
    return pairs


def _run_set(cell, pairs) -> dict[str, float]:
    from api_schemas.motion import TransitionOptionsModel
    from planning.errors import MotionError
    from planning.motion import plan_transition

    times, checks, straight, ok = [], [], 0, 0
    for k, (a, b) in enumerate(pairs):
        t0 = time.perf_counter()
        try:
            path = plan_transition(cell, a, b, TransitionOptionsModel(time_limit_s=2.0), seed=k)
        except MotionError:
            times.append(time.perf_counter() - t0)
            continue
        elapsed = time.perf_counter() - t0
        times.append(elapsed)
        ok += elapsed <= 2.0
        checks.append(path.stats.validity_checks)
        straight += path.stats.method == "straight_line"
    return {
        "n": len(pairs),
        "success": ok / len(pairs),
        "median_s": statistics.median(times),
        "p95_s": float(np.percentile(times, 95)),
        "checks": statistics.median(checks) if checks else 0.0,
        "straight": straight / len(pairs),
    }


def run() -> str:
    cell = _cell()
    rng = np.random.default_rng(20180618)
    probe = rng.uniform(cell.robot.limits.lower, cell.robot.limits.upper, size=(200, 6))
    check_s = median_time(lambda: [cell.is_valid(q) for q in probe], repeats=5) / len(probe)
    batch_s = median_time(lambda: cell.is_valid_many(probe), repeats=5) / len(probe)
    rows = []
    for name, local in (("whole joint range", False), ("viewpoint-like (+-0.75 rad)", True)):
        r = _run_set(cell, _pairs(cell, rng, local))
        rows.append(
            f"| {name} | {r['n']} | {100 * r['success']:.0f} % | {1e3 * r['median_s']:.1f} ms "
            f"| {r['median_s'] / TARGET_MEDIAN_S:.2f} | {1e3 * r['p95_s']:.0f} ms "
            f"| {r['median_s'] / check_s:.0f} | {r['checks']:.0f} | {100 * r['straight']:.0f} % |"
        )
    return "\n".join(
        [
            "## Motion: RRT-Connect transitions in the demo cell",
            "",
            f"Reference: one `cell.is_valid` = {1e6 * check_s:.0f} us "
            f"(`is_valid_many`: {1e6 * batch_s:.0f} us per configuration). Re-check step 10 mm "
            "of worst-case tool travel; straight line tried first; RRT-Connect seeded per "
            "transition, 2 s budget.",
            "",
            "| transitions | n | success <= 2 s | median | median / 50 ms target | p95 "
            "| median / one check | checks (median) | straight line |",
            "|---|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
