"""The acceptance criteria recomputed from an inspection's per-face maps by brute force, apart
from ``service.virtual.verdict``: plain loops and full distance matrices instead of its
k-d trees, sorted cumulative sums instead of its searchsorted, a breadth-first search
instead of its sparse connected components. Whole-part limits only."""

from __future__ import annotations

from typing import Any

import numpy as np

Z = 3.0  # the margin the criteria state (sigmas of the neighbourhood scatter)


def _tail(values: np.ndarray, areas: np.ndarray, share: float, high: bool) -> float:
    order = sorted(range(values.size), key=lambda i: (-values[i] if high else values[i], i))
    total, cum = float(areas.sum()), 0.0
    for i in order:
        cum += float(areas[i])
        if cum > share * total:
            return float(values[i])
    return float(values[order[-1]])


def _scatter(centres: np.ndarray, labels: np.ndarray, values: np.ndarray, radius: float,
             min_n: int) -> np.ndarray:  # fmt: skip
    out = np.full(values.size, np.nan)
    for lab in np.unique(labels):
        idx = np.flatnonzero(labels == lab)
        for start in range(0, idx.size, 512):
            rows = idx[start : start + 512]
            d = np.linalg.norm(centres[rows, None, :] - centres[None, idx, :], axis=2)
            for r, near in zip(rows, d <= radius * (1 + 1e-9), strict=True):
                v = values[idx[near]]
                if v.size >= min_n:
                    out[r] = 1.4826 * np.median(np.abs(v - np.median(v)))
    return out


def _groups(centres: np.ndarray, link: float) -> list[list[int]]:
    n, seen, out = len(centres), set(), []
    d = np.linalg.norm(centres[:, None] - centres[None], axis=2) if n else np.zeros((0, 0))
    for s in range(n):
        if s in seen:
            continue
        todo, group = [s], []
        seen.add(s)
        while todo:
            k = todo.pop()
            group.append(k)
            for j in np.flatnonzero(d[k] <= link):
                if int(j) not in seen:
                    seen.add(int(j))
                    todo.append(int(j))
        out.append(sorted(group))
    return out


def _wall(maps: dict[str, np.ndarray], which: str, limit: float, high: bool,
          lim: dict[str, Any], radius: float) -> str:  # fmt: skip
    wall, nominal, areas = maps["wall_m"], maps["nominal_m"], maps["areas_m2"]
    measured = np.isfinite(wall) & ~maps["defect"]
    if not measured.any():
        return "not_measured"
    vals = wall if which == "wall" else wall / nominal
    v = _tail(vals[measured], areas[measured], lim["wall_tail_share"], high)
    if (v <= limit) if high else (v >= limit):
        return "pass"
    idx = np.flatnonzero(measured)
    sigma = _scatter(maps["centres_m"][idx], maps["labels"][idx], vals[idx], radius, 5)
    z = Z * np.where(np.isfinite(sigma), sigma, np.inf)
    certain = (vals[idx] - z > limit) if high else (vals[idx] + z < limit)
    share = float(areas[idx][certain].sum() / areas[idx].sum())
    return "fail" if share > lim["wall_tail_share"] else "uncertain"


def recompute(maps: dict[str, np.ndarray], criteria: dict[str, Any]) -> dict[str, str]:
    """criterion name -> outcome of the whole-part limits of ``criteria`` (the request's
    JSON) on ``maps`` (areas_m2, centres_m, labels, nominal_m, wall_m, seen, defect)."""
    lim, out = criteria["part"], {}
    areas, seen, wall = maps["areas_m2"], maps["seen"], maps["wall_m"]
    radius = criteria["wall_scatter_radius_m"]
    for name, which, high in (("min_wall_m", "wall", False), ("max_wall_m", "wall", True),
                              ("min_wall_fraction", "fraction", False),
                              ("max_wall_fraction", "fraction", True)):  # fmt: skip
        if lim[name] is not None:
            out[name] = _wall(maps, which, lim[name], high, lim, radius)
    if lim["max_defect_area_m2"] is not None:
        called = np.flatnonzero(maps["defect"])
        groups = _groups(maps["centres_m"][called], criteria["defect_link_m"])
        worst = max((float(areas[called[g]].sum()) for g in groups), default=0.0)
        out["max_defect_area_m2"] = "pass" if worst <= lim["max_defect_area_m2"] else "fail"
    if lim["min_coverage"] is not None:
        cov = float(areas[seen].sum() / areas.sum())
        out["min_coverage"] = "pass" if cov >= lim["min_coverage"] else "fail"
    if lim["max_unresolved_share"] is not None:
        share = float(areas[seen & ~np.isfinite(wall)].sum() / areas[seen].sum())
        out["max_unresolved_share"] = "pass" if share <= lim["max_unresolved_share"] else "fail"
    return out


def verdict_of(outcomes: dict[str, str], rejecting: set[str]) -> str:
    """The verdict the outcomes make (``rejecting``: the criteria whose failure rejects)."""
    if any(o == "fail" and c in rejecting for c, o in outcomes.items()):
        return "rejected"
    return "accepted" if set(outcomes.values()) == {"pass"} else "needs_review"
