"""Candidate generation (sampling, aiming, tilts, rolls) and the reachability filter."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from api_schemas.coverage import CandidateOptionsModel
from planning.camera import Camera
from planning.viewpoints import (
    filter_reachable,
    generate_candidates,
    sample_surface,
)
from planning.visibility import OcclusionScene


def test_sampling_is_seeded_and_area_weighted() -> None:
    box = trimesh.creation.box(extents=[0.4, 0.1, 0.1])  # x faces: 0.01 m^2, others 0.04
    p1, n1, f1 = sample_surface(box, 20000, seed=3)
    p2, _, _ = sample_surface(box, 20000, seed=3)
    np.testing.assert_array_equal(p1, p2)
    on_x = np.abs(n1[:, 0]) > 0.5
    expected = 2 * 0.01 / box.area
    assert on_x.mean() == pytest.approx(expected, abs=4 * np.sqrt(expected / 20000))
    # samples lie on their face's plane and inside the box
    assert np.all(np.abs(np.einsum("ij,ij->i", p1 - box.triangles_center[f1], n1)) < 1e-12)
    assert np.all(np.abs(p1) <= np.array([0.2, 0.05, 0.05]) + 1e-12)


def test_candidates_aim_at_target_at_standoff_with_tilts_and_rolls() -> None:
    plate = trimesh.creation.box(extents=[0.3, 0.2, 0.003])
    cam = Camera()
    opts = CandidateOptionsModel(
        n_samples=10, tilts_rad=(0.0, np.deg2rad(30)), n_tilt_azimuths=4, rolls_rad=(0.0, 1.0)
    )
    c = generate_candidates(plate, cam, opts)
    assert len(c) == 10 * 5 * 2
    eye = c.poses[:, :3, 3]
    z = c.poses[:, :3, 2]
    d = c.targets - eye
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), cam.ideal_standoff_m, atol=1e-12)
    np.testing.assert_allclose(d / cam.ideal_standoff_m, z, atol=1e-12)
    normals = plate.face_normals[c.target_faces]
    tilt = np.degrees(np.arccos(np.clip(-np.einsum("ij,ij->i", z, normals), -1, 1)))
    assert sorted(set(np.round(tilt, 6))) == [0.0, 30.0]
    assert np.sum(np.isclose(tilt, 30.0)) == 10 * 4 * 2
    # the two rolls of a base pose share the optical axis and differ by 1 rad about it
    n = len(c) // 2
    np.testing.assert_allclose(c.poses[:n, :3, 2], c.poses[n:, :3, 2], atol=1e-12)
    cosr = np.einsum("ij,ij->i", c.poses[:n, :3, 0], c.poses[n:, :3, 0])
    np.testing.assert_allclose(cosr, np.cos(1.0), atol=1e-12)


class _FakeRobot:
    """IK: no solution for eyes with x < 0; two branches otherwise (q[0] = +-eye x)."""

    home = np.zeros(6)

    def ik(self, T: np.ndarray) -> list[np.ndarray]:
        x = T[0, 3]
        if x < 0:
            return []
        return [np.full(6, x), np.full(6, -x)]


def test_reachability_reports_every_drop_reason() -> None:
    plate = trimesh.creation.box(extents=[0.3, 0.2, 0.003])
    blocker = trimesh.creation.box(extents=[0.05, 0.05, 0.01])
    blocker.apply_translation([0.1, 0.05, 0.25])
    c = generate_candidates(plate, Camera(), CandidateOptionsModel(n_samples=200, tilts_rad=(0.0,)))

    def valid(qs: np.ndarray) -> np.ndarray:
        # a "collision" whenever the eye is beyond x = 0.1 for both branches
        return np.abs(qs[:, 0]) < 0.1

    cell = SimpleNamespace(robot=_FakeRobot(), is_valid_many=valid)
    kept, branches, rep = filter_reachable(c, cell, OcclusionScene(plate, [blocker]))
    eye = c.poses[:, :3, 3]
    seg = c.targets - eye
    blocked = OcclusionScene(plate, [blocker]).occluded(
        eye, seg / np.linalg.norm(seg, axis=1, keepdims=True), np.linalg.norm(seg, axis=1) - 1e-3
    )
    assert rep.dropped["target_occluded"] == blocked.sum() > 0
    assert rep.dropped["no_ik"] == np.sum(~blocked & (eye[:, 0] < 0)) > 0
    assert rep.dropped["collision"] == np.sum(~blocked & (eye[:, 0] >= 0.1)) > 0
    assert rep.n_kept == len(kept) == len(c) - sum(rep.dropped.values())
    assert all(len(b) == 2 for b in branches)
    assert np.all(kept.poses[:, 0, 3] < 0.1) and np.all(kept.poses[:, 0, 3] >= 0)
