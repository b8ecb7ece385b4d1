"""The planning chain end to end, checked stage against stage by independent recomputation."""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.coverage import CandidateOptionsModel, CoverageOptionsModel
from api_schemas.inspection import InspectionOptionsModel, InspectionPlanModel
from planning.parts import plate
from planning.pipeline import InspectionPlan, plan_inspection, stage_progress
from planning.pipeline.inspection import _SPANS


@pytest.fixture(scope="module")
def plan() -> InspectionPlan:
    part = plate(width_m=0.5, height_m=0.4, thickness_m=0.004, element_size_m=0.02)
    opts = CoverageOptionsModel(candidates=CandidateOptionsModel(n_samples=40), time_limit_s=5.0)
    return plan_inspection(part, options=InspectionOptionsModel(coverage=opts))


def test_motion_visits_the_planned_poses(plan: InspectionPlan) -> None:
    """Every visited joint configuration puts the camera exactly at its coverage pose."""
    robot = plan.cell.robot
    assert len(plan.motion.order) + len(plan.motion.failures) == len(plan.coverage.viewpoints)
    for vp_index, q in zip(plan.motion.order, plan.motion.viewpoint_q, strict=True):
        T = robot.tcp(q)
        want = plan.coverage.viewpoints[vp_index].pose
        np.testing.assert_allclose(T[:3, 3], want[:3, 3], atol=1e-6)
        np.testing.assert_allclose(T[:3, :3], want[:3, :3], atol=1e-6)


def test_trajectory_is_collision_free_and_dwells(plan: InspectionPlan) -> None:
    """Re-check the sampled 12 ms trajectory in the cell; the robot stands still at each view
    for at least the dwell (cold frames + pulse + cooling)."""
    _, q, qd, _ = plan.motion.sample(0.012)
    assert plan.cell.is_valid_many(q).all()
    dwell = plan.motion.options.dwell
    need = dwell.cold_frames_s + dwell.pulse_s + dwell.cooling_s
    for qv in plan.motion.viewpoint_q:
        at = np.max(np.abs(q - qv), axis=1) < 1e-6
        still = at & (np.max(np.abs(qd), axis=1) < 1e-9)
        assert still.sum() * 0.012 >= need - 0.05
    assert plan.motion.cycle_time_s == pytest.approx(
        plan.motion.motion_time_s + plan.motion.dwell_time_s
    )


def test_plate_is_covered_and_schema_round_trips(plan: InspectionPlan) -> None:
    # the plate's top and its rim are visible from above; its underside lies on the fixture side
    assert plan.coverage.area_coverage > 0.45
    model = plan.to_schema()
    again = InspectionPlanModel.model_validate_json(model.model_dump_json())
    assert again == model
    assert again.motion.cycle_time_s == pytest.approx(plan.motion.cycle_time_s)


def test_same_seed_same_plan(plan: InspectionPlan) -> None:
    part = plan.cell.part
    opts = CoverageOptionsModel(candidates=CandidateOptionsModel(n_samples=40), time_limit_s=5.0)
    again = plan_inspection(part, options=InspectionOptionsModel(coverage=opts))
    assert again.motion.order == plan.motion.order
    np.testing.assert_array_equal(again.motion.viewpoint_q, plan.motion.viewpoint_q)
    assert again.motion.cycle_time_s == plan.motion.cycle_time_s


def test_stage_progress_maps_into_spans() -> None:
    seen: list[tuple[str, float]] = []
    report = stage_progress(lambda s, f, m: seen.append((s, f)), "motion")
    report("legs", 0.0, "")
    report("legs", 0.5, "")
    report("legs", 2.0, "")  # clipped
    lo, hi = _SPANS["motion"]
    assert seen == [("motion/legs", lo), ("motion/legs", (lo + hi) / 2), ("motion/legs", hi)]
    # The spans tile 0..1 in order: the overall fraction never jumps back between stages.
    assert _SPANS["coverage"][0] == 0.0 and _SPANS["coverage"][1] == lo and hi == 1.0
