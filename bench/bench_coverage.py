"""End-to-end view planning of the demo bicycle frame in the default cell.

References measured or fixed in the same run: the paper's 85 % coverage and 0.82 mean
emissivity (fixed figures), the plain emission-map greedy at the same targets and its full
run (same candidates), the LP lower bounds (valid bound and the thresholded-cover proxy).
"""

from __future__ import annotations

import statistics
import time

from api_schemas.coverage import CoverageOptionsModel
from planning.camera import Camera
from planning.cell import build_cell
from planning.coverage import CoverageResult, plan_coverage
from planning.parts import bicycle_frame
from planning.robot import load_robot

PAPER_COVERAGE = 0.85
PAPER_MEAN_EMISSIVITY = 0.82


def run() -> str:
    part = bicycle_frame()
    cell = build_cell(load_robot("kr16_2"), part)
    times: list[float] = []
    res: CoverageResult | None = None
    for _ in range(2):  # two repeats: one run is 15-50 s on a shared 2-core machine
        t0 = time.perf_counter()
        res = plan_coverage(part, cell, Camera(), CoverageOptionsModel())
        times.append(time.perf_counter() - t0)
    assert res is not None
    s = res.stats
    t = statistics.median(times)
    n = len(res.viewpoints)
    rows = [
        f"| plan_coverage wall time (s), median of {len(times)} | {t:.1f} | target 60 s | {t / 60:.2f} |",
        f"| area coverage | {res.area_coverage:.3f} | paper 0.85 | {res.area_coverage / PAPER_COVERAGE:.3f} |",
        f"| mean emissivity (seen faces) | {res.mean_emissivity:.4f} | paper 0.82 | "
        f"{res.mean_emissivity / PAPER_MEAN_EMISSIVITY:.3f} |",
        f"| ceiling mean emissivity (all reachable views) | {s.ceiling_mean_emissivity:.4f} | paper 0.82 | "
        f"{s.ceiling_mean_emissivity / PAPER_MEAN_EMISSIVITY:.3f} |",
        f"| views (final: {s.solver}) | {n} | plain greedy at same targets: {s.greedy_viewpoints} | "
        f"{n / max(s.greedy_viewpoints, 1):.3f} |",
        f"| views | {n} | greedy run to convergence: {s.greedy_full_viewpoints} | "
        f"{n / max(s.greedy_full_viewpoints, 1):.3f} |",
        f"| views | {n} | valid LP lower bound {res.lower_bound:.2f} | "
        f"{n / max(res.lower_bound, 1e-9):.2f} |",
        f"| views | {n} | thresholded-cover LP bound {s.proxy_lower_bound:.2f} | "
        f"{n / max(s.proxy_lower_bound, 1e-9):.2f} |",
    ]
    secs = ", ".join(f"{k} {v:.1f} s" for k, v in s.seconds.items())
    return "\n".join(
        [
            "## View planning (coverage), demo bicycle frame, default cell",
            "",
            f"{s.n_faces} faces; {s.n_candidates_generated} candidates, {s.n_candidates_reachable} "
            f"reachable (dropped {s.dropped}); {s.n_rays} rays; effective targets coverage "
            f"{s.target_coverage_effective:.3f}, mean {s.target_mean_emissivity_effective:.4f} "
            f"(greedy stop: {s.greedy_stop_reason}). Stages (last run): {secs}.",
            "",
            "| figure | value | reference | ratio |",
            "|---|---|---|---|",
            *rows,
        ]
    )
