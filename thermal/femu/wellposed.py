"""The ARS's ill-posedness check: is the minimum unique within the bounds, how flat is it?

Evidence comes from FE runs only: the near-optimal runs (objective within ``tolerance`` of the
best), the multi-start's vote clusters and the end probes (the best point with one minor
parameter at either bound, run by :func:`thermal.femu.ars.ars_minimize`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from thermal.femu.evaluator import FERun

__all__ = ["IllPosedness", "VoteCluster", "end_probes", "illposedness"]


@dataclass(frozen=True)
class VoteCluster:
    """One minimum the starts converged to: inputs (d,), objective, votes, its run index."""

    x: np.ndarray
    objective: float
    votes: int
    run_index: int


@dataclass(frozen=True)
class IllPosedness:
    """Is the minimum unique within the bounds, and how flat is it?

    ``flatness`` (d,): extent of the runs within ``tolerance`` of the best, per parameter, as a
    fraction of its range. ``second_minimum``: a distinct vote cluster within the tolerance.
    """

    tolerance: float
    unique: bool
    flatness: np.ndarray
    flat_parameters: tuple[int, ...]
    second_minimum: VoteCluster | None
    near_optimal_runs: int

    @property
    def ill_posed(self) -> bool:
        return not self.unique or bool(self.flat_parameters)


def end_probes(u_best: np.ndarray, axes: Sequence[int]) -> list[np.ndarray]:
    """The best point with one parameter at its low, then its high bound (flatness check)."""
    out = []
    for i in axes:
        for end in (0.0, 1.0):
            p = u_best.copy()
            p[i] = end
            out.append(p)
    return out


def illposedness(
    runs: Sequence[FERun],
    bounds: np.ndarray,
    clusters: Sequence[VoteCluster],
    tolerance: float,
    cluster_tol: float,
) -> IllPosedness:
    """Uniqueness, flatness and second minimum from the runs and vote clusters (best first).

    ``bounds`` (d, 2); ``tolerance`` in objective units; ``cluster_tol`` in the unit cube.
    """
    lo, span = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    obj = np.array([r.objective for r in runs])
    best = float(np.min(obj))
    near = np.flatnonzero(obj <= best + tolerance)
    u = (np.array([runs[int(i)].x for i in near]) - lo) / span
    flatness = u.max(axis=0) - u.min(axis=0)
    best_u = (clusters[0].x - lo) / span
    # The end probes: a parameter whose two bounds are both near-optimal is flat throughout.
    near_u = {tuple(np.round(x, 12)) for x in u}
    for i in range(best_u.size):
        ends = []
        for end in (0.0, 1.0):
            p = best_u.copy()
            p[i] = end
            ends.append(tuple(np.round(p, 12)) in near_u)
        if all(ends):
            flatness[i] = 1.0
    second = next(
        (
            c
            for c in clusters[1:]
            if c.objective <= best + tolerance
            and np.linalg.norm((c.x - lo) / span - best_u) > cluster_tol
        ),
        None,
    )
    flat = tuple(int(i) for i in np.flatnonzero(flatness > 0.2))
    return IllPosedness(tolerance, second is None, flatness, flat, second, int(near.size))
