"""The coverage re-check of moved viewpoints, against a brute-force recomputation of the map."""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from api_schemas.coverage import CandidateOptionsModel, CoverageOptionsModel
from api_schemas.inspection import InspectionOptionsModel
from api_schemas.motion import MotionOptionsModel
from planning.camera import Camera
from planning.cell import build_cell, cell_occluders
from planning.coverage import (
    CoverageKeeper,
    CoverageResult,
    KeepOptions,
    coverage_keeper,
    plan_coverage,
)
from planning.emissivity import emissivity_from_schema
from planning.parts import plate, tube
from planning.pipeline import plan_inspection
from planning.robot import load_robot
from planning.sequencing import joint_travel_time, tolerance_pose
from planning.visibility import compute_visibility

OPTS = CoverageOptionsModel(candidates=CandidateOptionsModel(n_samples=40), time_limit_s=5.0)
TUBE_OPTS = CoverageOptionsModel(candidates=CandidateOptionsModel(n_samples=60), time_limit_s=5.0)


@dataclass
class Setup:
    part: Any
    cell: Any
    coverage: CoverageResult


@pytest.fixture(scope="module")
def setup() -> Setup:
    part = plate(width_m=0.5, height_m=0.4, thickness_m=0.004, element_size_m=0.02)
    cell = build_cell(load_robot("kr16_2"), part)
    return Setup(part, cell, plan_coverage(part, cell, None, OPTS))


def brute_force(
    s: Setup, poses: list[np.ndarray], opts: CoverageOptionsModel = OPTS
) -> tuple[bool, float, float, np.ndarray]:
    """Verdict from the full emission map of ``poses``: a fresh scene, every face, no cache."""
    mesh = s.cell.world_mesh_of_part()
    vis = compute_visibility(
        mesh,
        np.array(poses),
        Camera(),
        emissivity_from_schema(opts.emissivity),
        occluders=cell_occluders(s.cell.spec),
        options=opts.visibility,
    )
    best = np.asarray(vis.emissivity.max(axis=1).todense()).ravel()
    w = mesh.area_faces
    seen = best > 0
    cov = w[seen].sum() / w.sum()
    mean = float(np.dot(w, best) / w[seen].sum())
    plan = s.coverage.face_best_emissivity
    faces_ok = bool(np.all(best >= 0.95 * plan - 1e-9))
    st = s.coverage.stats
    goal_cov = min(st.target_coverage_effective, s.coverage.area_coverage)
    goal_mean = min(st.target_mean_emissivity_effective, s.coverage.mean_emissivity)
    kept = faces_ok and cov >= goal_cov - 1e-9 and mean >= goal_mean - 1e-9
    return kept, float(cov), mean, best


def test_keeper_matches_brute_force_over_a_sequence_of_moves(setup: Setup) -> None:
    """Random moves inside and beyond the refinement tolerances, committed when kept: every
    verdict and its figures equal those of the brute-force map of all current poses."""
    keeper = coverage_keeper(setup.coverage, setup.cell, None, OPTS)
    vps = setup.coverage.viewpoints
    poses = [vp.pose.copy() for vp in vps]
    rng = np.random.default_rng(3)
    scale = np.array([0.025, np.deg2rad(5.0), np.deg2rad(5.0), np.deg2rad(15.0)])
    verdicts = []
    for k in range(24):
        i = k % len(vps)
        u = rng.uniform(-1.0, 1.0, 4) * (1.0 if k % 2 else 3.0)
        pose = tolerance_pose(poses[i], vps[i].target_point, u * scale)
        trial = [*poses[:i], pose, *poses[i + 1 :]]
        kept, cov, mean, _ = brute_force(setup, trial)
        got, _ = keeper.check(i, pose)
        assert got.kept == kept
        assert got.area_coverage == pytest.approx(cov, abs=1e-12)
        assert got.mean_emissivity == pytest.approx(mean, abs=1e-12)
        assert keeper(i, pose) == kept
        if kept:
            poses[i] = pose
        verdicts.append(kept)
    # both outcomes occur, so the comparison above discriminates
    assert any(verdicts) and not all(verdicts)
    assert keeper.commits == sum(verdicts)


def test_identity_move_is_kept_and_changes_nothing(setup: Setup) -> None:
    keeper = coverage_keeper(setup.coverage, setup.cell, None, OPTS)
    for i, vp in enumerate(setup.coverage.viewpoints):
        v, (rows, vals) = keeper.check(i, vp.pose)
        assert v.kept and v.n_faces_below == 0 and v.worst_face_ratio == pytest.approx(1.0)
        assert v.area_coverage == pytest.approx(setup.coverage.area_coverage, abs=1e-12)
        assert v.mean_emissivity == pytest.approx(setup.coverage.mean_emissivity, abs=1e-12)
        # the recomputed column equals the plan's (same machinery, single pose, face subset)
        order = np.argsort(rows)
        np.testing.assert_array_equal(rows[order], np.sort(vp.seen_faces))
        np.testing.assert_array_equal(vals[order], vp.emissivity[np.argsort(vp.seen_faces)])


def test_camera_turned_away_is_rejected(setup: Setup) -> None:
    keeper = coverage_keeper(setup.coverage, setup.cell, None, OPTS)
    for i, vp in enumerate(setup.coverage.viewpoints):
        away = vp.pose.copy()
        away[:3, :3] = vp.pose[:3, :3] @ np.diag([1.0, -1.0, -1.0])  # view axis reversed
        v, (rows, _) = keeper.check(i, away)
        assert rows.size == 0
        won = np.count_nonzero(setup.coverage.face_best_viewpoint == i)
        assert not v.kept and v.n_faces_below > 0 and won > 0
        assert not keeper(i, away) and keeper.commits == 0
        others = [p.pose for p in setup.coverage.viewpoints]
        assert brute_force(setup, [*others[:i], away, *others[i + 1 :]])[0] is False


def test_keep_fraction_zero_still_holds_the_plan_targets(setup: Setup) -> None:
    """With no per-face requirement, a move is judged by coverage and mean emissivity alone."""
    keeper: CoverageKeeper = coverage_keeper(
        setup.coverage, setup.cell, None, OPTS, KeepOptions(face_keep_fraction=0.0)
    )
    vp = setup.coverage.viewpoints[0]
    away = vp.pose.copy()
    away[:3, :3] = vp.pose[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    v, _ = keeper.check(0, away)
    assert v.n_faces_below == 0
    assert v.area_coverage < keeper.goal[0] and not v.kept


@pytest.fixture(scope="module")
def tube_setup() -> Setup:
    part = tube()
    cell = build_cell(load_robot("kr16_2"), part)
    return Setup(part, cell, plan_coverage(part, cell, None, TUBE_OPTS))


def _tour_estimate(home: np.ndarray, qs: np.ndarray, limits: Any) -> float:
    stops = [home, *qs, home]
    return sum(
        joint_travel_time(a, b, limits.velocity, limits.acceleration)
        for a, b in itertools.pairwise(stops)
    )


@pytest.mark.slow
def test_refined_inspection_is_shorter_and_keeps_every_face(tube_setup: Setup) -> None:
    """End to end on the tube: refinement on never lengthens the tour, the robot executes the
    refined configurations (their travel estimate is the reported one), and the emission map
    recomputed from the refined poses keeps every face at >= 95 % of its planned best and the
    targets."""
    s = tube_setup
    # refinement sequences on straight-line leg costs: compare it with the same model
    straight = MotionOptionsModel(leg_costs="straight_line")
    off = plan_inspection(
        s.part, cell=s.cell, options=InspectionOptionsModel(coverage=TUBE_OPTS, motion=straight)
    )
    on = plan_inspection(
        s.part,
        cell=s.cell,
        options=InspectionOptionsModel(
            coverage=TUBE_OPTS, motion=MotionOptionsModel(refine_viewpoints=True)
        ),
    )
    ref = on.refinement
    assert off.refinement is None and ref is not None
    assert ref.travel_time_before_s == pytest.approx(off.motion.sequence_cost_s, rel=1e-9)
    assert on.motion.sequence_cost_s < off.motion.sequence_cost_s
    assert ref.travel_time_after_s == on.motion.sequence_cost_s
    assert set(ref.moved_viewpoints) == set(on.motion.refined_poses)
    # (with the KR 16-2 link hulls every tube viewpoint gets moved; before, some stayed)
    assert 0 < len(ref.moved_viewpoints) <= len(on.coverage.viewpoints)
    robot = on.cell.robot
    assert not on.motion.failures
    executed = _tour_estimate(robot.home, on.motion.viewpoint_q, robot.limits)
    assert executed == pytest.approx(ref.travel_time_after_s, rel=1e-9)
    poses = [on.motion.refined_poses.get(i, vp.pose) for i, vp in enumerate(on.coverage.viewpoints)]
    for vp, q in zip(on.motion.order, on.motion.viewpoint_q, strict=True):
        np.testing.assert_allclose(robot.tcp(q), poses[vp], atol=1e-6)
    kept, cov, mean, best = brute_force(s, poses, TUBE_OPTS)
    assert kept
    assert cov == pytest.approx(ref.area_coverage_after, abs=1e-12)
    assert mean == pytest.approx(ref.mean_emissivity_after, abs=1e-12)
    seen = on.coverage.face_best_emissivity > 0
    ratio = best[seen] / on.coverage.face_best_emissivity[seen]
    assert ratio.min() == pytest.approx(ref.worst_face_ratio, abs=1e-12)
    assert ratio.min() >= 0.95 - 1e-9
    model = on.to_schema()
    assert model.refinement is not None
    assert model.refinement.travel_time_after_s == ref.travel_time_after_s
