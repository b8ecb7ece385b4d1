"""End-to-end view planning of the demo bicycle frame in the default cell.

References measured or fixed in the same run: the previous defaults (no refill round, no
swaps, 85 % target), the previous candidates held to the new 92 % target (with the swaps), the paper's 85 % coverage and
0.82 mean emissivity (fixed figures), the plain emission-map greedy at the same targets and
its full run (same candidates), the LP lower bounds (valid bound and the thresholded-cover
proxy). The set-cover solvers against the OR-Library optima are in ``bench_setcover``.
"""

from __future__ import annotations

import statistics
import time

from api_schemas.coverage import CandidateOptionsModel, CoverageOptionsModel
from planning.camera import Camera
from planning.cell import Cell, build_cell
from planning.coverage import CoverageResult, plan_coverage
from planning.parts import Part, bicycle_frame
from planning.robot import load_robot

PAPER_COVERAGE = 0.85
PAPER_MEAN_EMISSIVITY = 0.82
# The defaults before the refill round, the two-for-one swaps and issue 15's target
# (2026-12-16).
PREVIOUS = CoverageOptionsModel(
    candidates=CandidateOptionsModel(refill_samples=0), target_coverage=0.85, swap_max_pairs=0
)


def _timed(
    part: Part, cell: Cell, options: CoverageOptionsModel, repeats: int
) -> tuple[CoverageResult, float]:
    times: list[float] = []
    res: CoverageResult | None = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = plan_coverage(part, cell, Camera(), options)
        times.append(time.perf_counter() - t0)
    assert res is not None
    return res, statistics.median(times)


def _against(
    label: str, new: CoverageResult, t_new: float, old: CoverageResult, t_old: float
) -> list[str]:
    n, m = len(new.viewpoints), len(old.viewpoints)
    a, b = new.stats.achievable_coverage, old.stats.achievable_coverage
    return [
        f"| reachable ceiling (coverage) | {a:.4f} | {label}: {b:.4f} | {a / b:.3f} |",
        f"| area coverage | {new.area_coverage:.4f} | {label}: {old.area_coverage:.4f} | "
        f"{new.area_coverage / old.area_coverage:.3f} |",
        f"| mean emissivity | {new.mean_emissivity:.4f} | {label}: {old.mean_emissivity:.4f} | "
        f"{new.mean_emissivity / old.mean_emissivity:.3f} |",
        f"| views | {n} | {label}: {m} | {n / max(m, 1):.3f} |",
        f"| plan_coverage wall time (s) | {t_new:.1f} | {label}: {t_old:.1f} | {t_new / t_old:.2f} |",
    ]


def run() -> str:
    part = bicycle_frame()
    cell = build_cell(load_robot("kr16_2"), part)
    # two repeats: one run is 15-50 s on a shared 2-core machine
    res, t = _timed(part, cell, CoverageOptionsModel(), 2)
    old, t_old = _timed(part, cell, PREVIOUS, 2)
    old92, t_old92 = _timed(part, cell, PREVIOUS.model_copy(update={"target_coverage": 0.92}), 1)
    s = res.stats
    n = len(res.viewpoints)
    rows = [
        f"| plan_coverage wall time (s), median of 2 | {t:.1f} | target 60 s | {t / 60:.2f} |",
        *_against("previous defaults", res, t, old, t_old),
        *_against("previous candidates, 92 % target", res, t, old92, t_old92),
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
            f"{s.n_faces} faces; {s.n_candidates_generated} candidates (both rounds), "
            f"{s.n_candidates_reachable} reachable (dropped {s.dropped}); {s.n_rays} rays; "
            f"effective targets coverage {s.target_coverage_effective:.3f}, mean "
            f"{s.target_mean_emissivity_effective:.4f} (greedy stop: {s.greedy_stop_reason}). "
            f"Stages (last run): {secs}.",
            "",
            "| figure | value | reference | ratio |",
            "|---|---|---|---|",
            *rows,
        ]
    )
