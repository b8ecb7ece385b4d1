"""The verdict on hand-made maps: a strip of faces whose figures are worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.verdict import AcceptanceCriteriaModel, LimitsModel
from service.errors import JobInputError
from service.virtual.verdict import InspectionMap, evaluate, tail_value

NOMINAL = 2e-3
AREA = 1.5e-5  # m^2 per face: one face is within the 25 mm^2 default, two neighbours exceed it


def strip(n: int = 10, wall: np.ndarray | None = None, defect: tuple[int, ...] = (),
          seen: np.ndarray | None = None) -> InspectionMap:  # fmt: skip
    """n faces in a row, centres at x = 1.5 i cm (neighbours within the 20 mm defect link,
    next but one not); the first half is region 'a', the rest 'b'."""
    called = np.zeros(n, dtype=bool)
    called[list(defect)] = True
    return InspectionMap(
        face_areas_m2=np.full(n, AREA),
        face_centres_m=np.column_stack([np.arange(n) * 0.015, np.zeros(n), np.zeros(n)]),
        face_labels=(np.arange(n) >= n // 2).astype(np.int64),
        label_names=("a", "b"),
        nominal_m=np.full(n, NOMINAL),
        wall_m=np.full(n, NOMINAL) if wall is None else wall,
        seen=np.ones(n, dtype=bool) if seen is None else seen,
        defect=called,
    )


def outcome(v, criterion: str, scope: str = "part"):  # type: ignore[no-untyped-def]
    return next(c for c in v.criteria if c.criterion == criterion and c.scope == scope)


def test_a_sound_fully_seen_part_is_accepted_with_its_figures() -> None:
    v = evaluate(strip(), AcceptanceCriteriaModel())
    assert v.verdict == "accepted" and v.failed_regions == []
    assert outcome(v, "min_wall_fraction").measured == pytest.approx(1.0)
    assert outcome(v, "min_coverage").measured == pytest.approx(1.0)
    assert outcome(v, "max_unresolved_share").measured == 0.0
    assert outcome(v, "max_defect_area_m2").measured == 0.0
    assert {c.outcome for c in v.criteria} == {"pass"}


def test_a_defect_larger_than_allowed_rejects_and_names_where_it_is() -> None:
    wall = np.full(10, NOMINAL)
    wall[[2, 3]] = 0.5e-3  # the delamination reads as a wall of its depth
    crit = AcceptanceCriteriaModel(part=LimitsModel(max_defect_wall_loss_m=1e-3))
    v = evaluate(strip(wall=wall, defect=(2, 3)), crit)
    assert v.verdict == "rejected"
    area = outcome(v, "max_defect_area_m2")
    assert (area.measured, area.limit, area.outcome) == (pytest.approx(2 * AREA), 2.5e-5, "fail")
    loss = outcome(v, "max_defect_wall_loss_m")
    assert loss.measured == pytest.approx(1.5e-3) and loss.outcome == "fail"
    # the called faces are judged by the defect limits, not by the wall limits
    assert outcome(v, "min_wall_fraction").outcome == "pass"
    (r, r2) = v.failed_regions
    assert (r.region, r.face_ids, r.area_m2) == ("a", [2, 3], pytest.approx(2 * AREA))
    assert r.centroid_m == pytest.approx((0.0375, 0.0, 0.0))
    assert r2.criterion == "max_defect_wall_loss_m" and r2.face_ids == [2, 3]


def test_two_separate_small_defects_are_each_within_the_area_limit() -> None:
    v = evaluate(strip(defect=(1, 3)), AcceptanceCriteriaModel())
    assert outcome(v, "max_defect_area_m2").measured == pytest.approx(AREA)
    assert v.verdict == "accepted"
    strict = AcceptanceCriteriaModel(part=LimitsModel(max_defect_area_m2=0.0))
    v0 = evaluate(strip(defect=(1, 3)), strict)
    assert v0.verdict == "rejected" and [r.face_ids for r in v0.failed_regions] == [[1], [3]]


def test_the_wall_tail_leaves_out_a_single_outlier_face() -> None:
    wall = np.full(100, NOMINAL)
    wall[7] = 0.5 * NOMINAL  # one face in 100: 1 % of the area
    v = evaluate(strip(100, wall=wall), AcceptanceCriteriaModel())
    assert outcome(v, "min_wall_fraction").measured == pytest.approx(1.0)
    # exact; the scatter from the 3 faces either side (the strip's faces are 15 mm apart):
    # theirs is nil, so the outlier is beyond the limit for certain
    exact = AcceptanceCriteriaModel(part=LimitsModel(wall_tail_share=0.0),
                                    wall_scatter_radius_m=0.05)  # fmt: skip
    v0 = evaluate(strip(100, wall=wall), exact)
    assert v0.verdict == "rejected"
    assert outcome(v0, "min_wall_fraction").measured == pytest.approx(0.5)
    assert [(r.region, r.face_ids) for r in v0.failed_regions] == [("a", [7])]


def test_tail_value_by_hand() -> None:
    vals, w = np.array([3.0, 1.0, 2.0, 4.0]), np.array([1.0, 1.0, 2.0, 1.0])
    # ascending 1 (w 1), 2 (w 2), 3, 4: cumulative 1, 3, 4, 5; 20 % of 5 = 1 -> passed at "2"
    assert tail_value(vals, w, 0.2, high=False) == 2.0
    assert tail_value(vals, w, 0.0, high=False) == 1.0
    assert tail_value(vals, w, 0.0, high=True) == 4.0
    assert tail_value(vals, w, 0.25, high=True) == 3.0  # 4 (cum 1) then 3 (cum 2 > 1.25)


def test_too_little_seen_or_resolved_needs_review() -> None:
    seen = np.zeros(10, dtype=bool)
    seen[:4] = True  # 40 % < 50 %
    wall = np.where(seen, NOMINAL, np.nan)
    v = evaluate(strip(wall=wall, seen=seen), AcceptanceCriteriaModel())
    assert v.verdict == "needs_review"
    assert outcome(v, "min_coverage").measured == pytest.approx(0.4)
    wall = np.full(10, NOMINAL)
    wall[:3] = np.nan  # seen but unresolved: 30 % > 20 %
    v = evaluate(strip(wall=wall), AcceptanceCriteriaModel())
    assert v.verdict == "needs_review"
    assert outcome(v, "max_unresolved_share").measured == pytest.approx(0.3)


def test_a_region_limit_is_judged_on_that_region_only() -> None:
    wall = np.full(10, NOMINAL)
    wall[5:] = 2.2e-3  # region b: 10 % over nominal, within the part's 1.15
    crit = AcceptanceCriteriaModel(regions={"b": LimitsModel(max_wall_m=2.1e-3)},
                                   wall_scatter_radius_m=0.05)  # fmt: skip
    v = evaluate(strip(wall=wall), crit)
    assert v.verdict == "rejected"
    assert outcome(v, "max_wall_fraction").outcome == "pass"
    b = outcome(v, "max_wall_m", "b")
    assert (b.measured, b.outcome) == (pytest.approx(2.2e-3), "fail")
    assert [(r.scope, r.region, r.face_ids) for r in v.failed_regions] == [
        ("b", "b", [5, 6, 7, 8, 9])
    ]


def test_a_region_without_a_resolved_wall_needs_review() -> None:
    wall = np.full(10, NOMINAL)
    wall[5:] = np.nan
    seen = np.arange(10) < 5
    crit = AcceptanceCriteriaModel(
        part=LimitsModel(min_coverage=None, max_unresolved_share=None),
        regions={"b": LimitsModel(min_coverage=None, max_unresolved_share=None)},
    )
    v = evaluate(strip(wall=wall, seen=seen), crit)
    assert v.verdict == "needs_review"
    assert outcome(v, "min_wall_fraction", "b").outcome == "not_measured"


def test_an_unknown_region_is_an_input_error() -> None:
    with pytest.raises(JobInputError, match="'c' is not a region"):
        evaluate(strip(), AcceptanceCriteriaModel(regions={"c": LimitsModel()}))


def test_the_report_block_states_the_verdict_and_where() -> None:
    from service.virtual.verdict_report import verdict_blocks

    v = evaluate(strip(defect=(2, 3)), AcceptanceCriteriaModel())
    text, table = verdict_blocks(v.model_dump(mode="json"))
    assert text.text.startswith("Verdict: REJECTED.")  # type: ignore[union-attr]
    assert "max_defect_area_m2 on a (2 faces, 30 mm² around (38, 0, 0) mm)" in text.text  # type: ignore[union-attr]
    assert len(table.rows) == len(v.criteria)  # type: ignore[union-attr]
