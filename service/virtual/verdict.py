"""The verdict of an inspection: acceptance criteria judged on the mapped result.

Pure functions over an ``InspectionMap`` (per-face wall, defect calls, what was seen); no
physics here. Per scope (the whole part, or one labelled region):

- wall limits take the area-weighted tails of the measured wall outside the defect calls:
  the low figure is the wall of the first face (ascending) at which the cumulative area passes
  ``wall_tail_share`` of the measured area, the high figure likewise from the top (share 0:
  the extreme values). A tail beyond the limit fails (rejects) only if more than that share
  of the area is beyond it by ``WALL_MARGIN_SIGMAS`` of its own uncertainty, the scatter of
  the measured walls around it (``wall_scatter``; the analysis' own 1-sigma understates it
  2.8 times on the quick demo's weakly lit walls); otherwise the criterion is ``uncertain``
  and the verdict needs_review: a noisy reading of a sound wall is not a thin wall;
- defect limits take each group of called faces, linked when their centres are within
  ``defect_link_m`` of each other (single linkage: the mapped faces of one delamination leave
  gaps where no view resolved the wall): its area, and its wall loss, the median over the
  group of nominal minus the defect's depth (the detection's where it gives one, else the
  measured wall: a delamination read as a wall of its depth);
- coverage is the seen share of the scope's area, the unresolved share the seen area without a
  resolved wall over the seen area.

Wall and defect failures reject; an uncertain wall limit, coverage, unresolved share and a limit that could not be
measured (no wall resolved in the scope) make the verdict needs_review.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from api_schemas.verdict import (
    AcceptanceCriteriaModel,
    CriterionOutcomeModel,
    FailedRegionModel,
    LimitsModel,
    VerdictModel,
)
from planning.parts import Part
from service.errors import JobInputError

__all__ = [
    "MIN_NEIGHBOURS",
    "WALL_MARGIN_SIGMAS",
    "InspectionMap",
    "defect_groups",
    "evaluate",
    "inspection_map",
    "tail_value",
    "wall_scatter",
]

# A face is beyond a wall limit for certain when its reading is 3 sigmas past it: noise alone
# puts norm.sf(3) = 0.13 % of a wall lying exactly at the limit there, a tenth of the default
# 2 % tail share, so a wall within its limit is not rejected for its noise.
WALL_MARGIN_SIGMAS = 3.0
MIN_NEIGHBOURS = 5  # measured faces (itself included) a scatter is estimated from
_MAD_TO_SIGMA = 1.4826  # 1 / norm.ppf(0.75): the MAD of a Gaussian is 0.6745 sigma


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class InspectionMap:
    """What an inspection mapped onto a mesh of F faces.

    face_areas_m2 (F,) m^2; face_centres_m (F, 3) m, part frame; face_labels (F,) int index
    into label_names; nominal_m (F,) m the CAD's wall; wall_m (F,) m the mapped wall (NaN
    unseen or unresolved); seen (F,) bool a view saw the face; defect (F,) bool called
    defects.
    """

    face_areas_m2: np.ndarray
    face_centres_m: np.ndarray
    face_labels: np.ndarray
    label_names: tuple[str, ...]
    nominal_m: np.ndarray
    wall_m: np.ndarray
    seen: np.ndarray
    defect: np.ndarray
    defect_depth_m: np.ndarray | None = None


def tail_value(values: np.ndarray, weights: np.ndarray, share: float, high: bool) -> float:
    """The value (ascending; descending with ``high``) of the first face at which the
    cumulative weight exceeds ``share`` of the total. ``values``, ``weights`` (n,), n >= 1."""
    order = np.argsort(-values if high else values, kind="stable")
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, share * cum[-1], side="right"))
    return float(values[order[min(k, order.size - 1)]])


def _row_median(a: np.ndarray, count: np.ndarray) -> np.ndarray:
    """The median of each row's first ``count`` finite values (NaN pads; sorting puts them
    last), without numpy's slow masked nanmedian; NaN for an empty row."""
    a = np.sort(a, axis=1)
    lo = np.take_along_axis(a, np.maximum(count - 1, 0)[:, None] // 2, axis=1)[:, 0]
    hi = np.take_along_axis(a, np.minimum(count // 2, a.shape[1] - 1)[:, None], axis=1)[:, 0]
    return np.where(count > 0, 0.5 * (lo + hi), np.nan)


def wall_scatter(m: InspectionMap, values: np.ndarray, measured: np.ndarray,
                 radius_m: float) -> np.ndarray:  # fmt: skip
    """(F,) the 1-sigma scatter of ``values`` (F,) around each ``measured`` (F,) bool face:
    1.4826 x the median absolute deviation of the measured faces of its label within
    ``radius_m`` of its centre (itself included); NaN unmeasured or with fewer than
    ``MIN_NEIGHBOURS``. Robust: a lone outlier does not widen its neighbours' scatter."""
    out = np.full(values.size, np.nan)
    idx = np.flatnonzero(measured)
    if idx.size == 0:
        return out
    centres = m.face_centres_m[idx]
    tree = cKDTree(centres)
    width = int(tree.query_ball_point(centres, radius_m, return_length=True).max())
    _, near = tree.query(centres, k=max(width, 2), distance_upper_bound=radius_m * (1 + 1e-9))
    near = near.reshape(idx.size, -1)
    ok = near < idx.size  # the missing neighbours are index idx.size
    safe = np.where(ok, near, 0)
    labels = m.face_labels[idx]
    ok &= labels[safe] == labels[:, None]
    padded = np.where(ok, values[idx][safe], np.nan)
    count = np.isfinite(padded).sum(axis=1)
    centre = _row_median(padded, count)
    mad = _row_median(np.abs(padded - centre[:, None]), count)
    out[idx] = np.where(count >= MIN_NEIGHBOURS, _MAD_TO_SIGMA * mad, np.nan)
    return out


def _scope_mask(m: InspectionMap, scope: str) -> np.ndarray:
    if scope == "part":
        return np.ones(m.face_areas_m2.size, dtype=bool)
    if scope not in m.label_names:
        raise JobInputError(
            f"criteria.regions: {scope!r} is not a region of the part; its regions are "
            f"{list(m.label_names)}"
        )
    return np.asarray(m.face_labels == m.label_names.index(scope))


def _failed(m: InspectionMap, criterion: str, scope: str, faces: np.ndarray,
            measured: float | None) -> FailedRegionModel:  # fmt: skip
    """The failing ``faces`` (k,) int as one region: majority label, area, centroid."""
    a = m.face_areas_m2[faces]
    labels = np.bincount(m.face_labels[faces], minlength=len(m.label_names))
    centre = (m.face_centres_m[faces] * a[:, None]).sum(axis=0) / max(float(a.sum()), 1e-300)
    return FailedRegionModel(
        criterion=criterion,
        scope=scope,
        region=m.label_names[int(np.argmax(labels))],
        area_m2=float(a.sum()),
        centroid_m=(float(centre[0]), float(centre[1]), float(centre[2])),
        face_ids=sorted(int(f) for f in faces),
        measured=measured,
    )


def _by_label(m: InspectionMap, criterion: str, scope: str, bad: np.ndarray,
              value: np.ndarray, high: bool) -> list[FailedRegionModel]:  # fmt: skip
    """One failed region per part label among the ``bad`` (F,) faces; measured = the
    label's worst ``value`` (the largest with ``high``, else the smallest)."""
    out = []
    for label in np.unique(m.face_labels[bad]):
        faces = np.flatnonzero(bad & (m.face_labels == label))
        worst = np.max(value[faces]) if high else np.min(value[faces])
        out.append(_failed(m, criterion, scope, faces, float(worst)))
    return out


Judged = tuple[list[CriterionOutcomeModel], list[FailedRegionModel]]


def _outcome(criterion: str, scope: str, measured: float | None, limit: float, ok: bool,
             effect: str, outcome: str | None = None,
             uncertainty: float | None = None) -> CriterionOutcomeModel:  # fmt: skip
    if outcome is None:
        outcome = "not_measured" if measured is None else ("pass" if ok else "fail")
    return CriterionOutcomeModel.model_validate(
        {"criterion": criterion, "scope": scope, "measured": measured, "limit": limit,
         "outcome": outcome, "uncertainty": uncertainty, "effect": effect}
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class _Walls:
    """The measured faces (F,) bool (a resolved wall, no defect call), the wall and its
    fraction of nominal (F,) and each one's scatter (F,) (``wall_scatter``)."""

    measured: np.ndarray
    values: dict[str, np.ndarray]
    sigma: dict[str, np.ndarray]


def _wall_figures(m: InspectionMap, radius_m: float) -> _Walls:
    measured = np.isfinite(m.wall_m) & ~m.defect
    fraction = np.where(measured, m.wall_m / np.where(measured, m.nominal_m, 1.0), np.nan)
    values = {"wall": m.wall_m, "fraction": fraction}
    sigma = {k: wall_scatter(m, v, measured, radius_m) for k, v in values.items()}
    return _Walls(measured, values, sigma)


def _wall_outcome(m: InspectionMap, w: _Walls, which: str, mask: np.ndarray, limit: float,
                  share: float, high: bool) -> tuple[float, str, float | None]:  # fmt: skip
    """(tail figure, outcome, the scope's scatter) of one wall limit on the ``mask`` faces."""
    use = mask & w.measured
    values, sigma, a = w.values[which], w.sigma[which], m.face_areas_m2
    v = tail_value(values[use], a[use], share, high)
    known = use & np.isfinite(sigma)
    scatter = tail_value(sigma[known], a[known], 0.5, False) if known.any() else None
    if (v <= limit) if high else (v >= limit):
        return v, "pass", scatter
    z = WALL_MARGIN_SIGMAS * np.where(known, sigma, np.inf)
    certain = use & ((values - z > limit) if high else (values + z < limit))
    beyond = float(a[certain].sum() / a[use].sum())
    return v, ("fail" if beyond > share else "uncertain"), scatter


def _walls(m: InspectionMap, w: _Walls, scope: str, mask: np.ndarray,
           lim: LimitsModel) -> Judged:  # fmt: skip
    checks: list[tuple[str, float | None, str, bool]] = [
        ("min_wall_m", lim.min_wall_m, "wall", False),
        ("max_wall_m", lim.max_wall_m, "wall", True),
        ("min_wall_fraction", lim.min_wall_fraction, "fraction", False),
        ("max_wall_fraction", lim.max_wall_fraction, "fraction", True),
    ]
    measured = mask & w.measured
    outcomes, failed = [], []
    for name, limit, which, high in checks:
        if limit is None:
            continue
        if not measured.any():
            outcomes.append(_outcome(name, scope, None, limit, False, "reject"))
            continue
        v, result, scatter = _wall_outcome(m, w, which, mask, limit, lim.wall_tail_share, high)
        outcomes.append(_outcome(name, scope, v, limit, result == "pass", "reject", result,
                                 scatter))  # fmt: skip
        if result != "pass":
            values = w.values[which]
            bad = measured & ((values > limit) if high else (values < limit))
            failed += _by_label(m, name, scope, bad, values, high)
    return outcomes, failed


def defect_groups(m: InspectionMap, mask: np.ndarray, link_m: float) -> list[np.ndarray]:
    """Groups (face indices, ascending) of the defect faces inside ``mask`` (F,) bool whose
    centres are within ``link_m`` (m) of another face of the group, by their first face."""
    faces = np.flatnonzero(m.defect & mask)
    if faces.size == 0:
        return []
    pairs = cKDTree(m.face_centres_m[faces]).query_pairs(link_m, output_type="ndarray")
    n = faces.size
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    return [faces[comp == c] for c in dict.fromkeys(comp.tolist())]


def _defects(m: InspectionMap, scope: str, mask: np.ndarray, lim: LimitsModel,
             link_m: float) -> Judged:  # fmt: skip
    groups = defect_groups(m, mask, link_m)

    def loss(g: np.ndarray) -> float:
        depth = m.wall_m[g]
        if m.defect_depth_m is not None and np.isfinite(m.defect_depth_m[g]).any():
            depth = m.defect_depth_m[g]
        ok = np.isfinite(depth)
        return float(np.median(m.nominal_m[g][ok] - depth[ok])) if ok.any() else 0.0

    outcomes, failed = [], []
    figures: list[tuple[str, float | None, Callable[[np.ndarray], float]]] = [
        ("max_defect_area_m2", lim.max_defect_area_m2, lambda g: float(m.face_areas_m2[g].sum())),
        ("max_defect_wall_loss_m", lim.max_defect_wall_loss_m, loss),
    ]
    for name, limit, figure in figures:
        if limit is None:
            continue
        values = [figure(g) for g in groups]
        worst = max(values, default=0.0)
        outcomes.append(_outcome(name, scope, worst, limit, worst <= limit, "reject"))
        failed += [
            _failed(m, name, scope, g, v) for g, v in zip(groups, values, strict=True) if v > limit
        ]
    return outcomes, failed


def _review(m: InspectionMap, scope: str, mask: np.ndarray, lim: LimitsModel) -> Judged:
    a = m.face_areas_m2
    seen = mask & m.seen
    outcomes = []
    if lim.min_coverage is not None:
        cov = float(a[seen].sum() / a[mask].sum()) if mask.any() else 0.0
        outcomes.append(
            _outcome("min_coverage", scope, cov, lim.min_coverage, cov >= lim.min_coverage,
                     "review")
        )  # fmt: skip
    if lim.max_unresolved_share is not None:
        share = None
        if seen.any():
            share = float(a[seen & ~np.isfinite(m.wall_m)].sum() / a[seen].sum())
        ok = share is not None and share <= lim.max_unresolved_share
        outcomes.append(
            _outcome("max_unresolved_share", scope, share, lim.max_unresolved_share, ok, "review")
        )
    return outcomes, []


def evaluate(m: InspectionMap, criteria: AcceptanceCriteriaModel) -> VerdictModel:
    """Judge every limit of ``criteria`` on ``m``; the verdict and where the part failed."""
    outcomes: list[CriterionOutcomeModel] = []
    failed: list[FailedRegionModel] = []
    walls = _wall_figures(m, criteria.wall_scatter_radius_m)
    for scope, lim in [("part", criteria.part), *sorted(criteria.regions.items())]:
        mask = _scope_mask(m, scope)
        for o, f in (
            _walls(m, walls, scope, mask, lim),
            _defects(m, scope, mask, lim, criteria.defect_link_m),
            _review(m, scope, mask, lim),
        ):
            outcomes += o
            failed += f
    if any(o.outcome == "fail" and o.effect == "reject" for o in outcomes):
        verdict = "rejected"
    elif any(o.outcome != "pass" for o in outcomes):
        verdict = "needs_review"
    else:
        verdict = "accepted"
    return VerdictModel.model_validate(
        {"verdict": verdict, "criteria": outcomes, "failed_regions": failed,
         "acceptance": criteria}
    )  # fmt: skip


def inspection_map(
    part: Part,
    wall_m: np.ndarray,
    face_view: np.ndarray,
    defect: np.ndarray,
    defect_depth_m: np.ndarray | None = None,
) -> InspectionMap:
    """The map of an inspection of ``part``: ``wall_m`` (F,) m mapped wall (NaN unresolved),
    ``face_view`` (F,) int the view each face was taken from (-1 unseen), ``defect`` (F,) bool
    the called defects and ``defect_depth_m`` (F,) m their depth
    (``service.virtual.twin.inspect.VirtualInspection``'s fields)."""
    mesh = part.mesh
    return InspectionMap(
        face_areas_m2=np.asarray(mesh.area_faces, dtype=np.float64),
        face_centres_m=np.asarray(mesh.triangles_center, dtype=np.float64),
        face_labels=np.asarray(part.face_labels, dtype=np.int64),
        label_names=tuple(part.label_names),
        nominal_m=np.asarray(part.face_thickness_m, dtype=np.float64),
        wall_m=np.asarray(wall_m, dtype=np.float64),
        seen=np.asarray(face_view) >= 0,
        defect=np.asarray(defect, dtype=bool),
        defect_depth_m=None if defect_depth_m is None else np.asarray(defect_depth_m, dtype=float),
    )
