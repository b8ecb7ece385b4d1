"""The default cell with the real demo bicycle frame: placement and reachability."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def cell(demo_cell):
    return demo_cell  # build_cell(load_robot("kr16_2"), parts.bicycle_frame()), once per worker


def _look_at(cam: np.ndarray, target: np.ndarray) -> np.ndarray:
    z = (target - cam) / np.linalg.norm(target - cam)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = cam
    return T


def test_bottom_bracket_on_the_fixture(cell):
    # BB shell radius 25 mm rests on the post top (0.575 m): BB centre at (1.1, 0, 0.6).
    np.testing.assert_allclose(cell.part_pose[:3, 3], [1.1, 0.0, 0.6], atol=1e-9)
    lo, hi = cell.world_mesh_of_part().bounds
    assert lo[2] == pytest.approx(0.575, abs=1e-9)
    assert 0.6 < lo[0] < 0.7 and 1.45 < hi[0] < 1.55  # head tube towards the robot


def test_home_free_with_margin(cell):
    assert cell.is_valid(cell.robot.home)
    assert cell.min_distance(cell.robot.home) > 0.05


@pytest.mark.parametrize("side", [1.0, -1.0])
@pytest.mark.parametrize("label", ["down_tube", "seat_tube", "top_tube", "head_tube"])
def test_tube_seen_from_both_sides(cell, label, side):
    """A camera 0.4 m off each side of the frame plane, facing the tube, has a valid branch."""
    part = cell.part
    idx = part.label_names.index(label)
    mesh = cell.world_mesh_of_part()
    target = mesh.triangles_center[part.face_labels == idx].mean(axis=0)
    sols = cell.robot.ik(_look_at(target + np.array([0.0, 0.4 * side, 0.0]), target))
    assert any(cell.is_valid(q) for q in sols)


def test_many_matches_single_on_bicycle(cell, rng):
    r = cell.robot
    qs = rng.uniform(r.limits.lower, r.limits.upper, size=(200, 6))
    np.testing.assert_array_equal(cell.is_valid_many(qs), [cell.is_valid(q) for q in qs])


def test_side_surfaces_reachable_from_both_sides(cell):
    """Most side-facing surface points (normals within 45 deg of +-y, both sides of the frame
    plane) have a valid camera pose 0.4 m along the normal (6 rolls, or tilted 20 deg towards
    the robot). The placement study in CellSpecModel found ~96 %; require 85 %."""
    mesh = cell.world_mesh_of_part()
    pts, fi = mesh.sample(400, return_index=True, seed=5)
    nrm = mesh.face_normals[fi]
    side = np.abs(nrm[:, 1]) > 0.7
    pts, nrm = pts[side][:80], nrm[side][:80]
    assert (nrm[:, 1] > 0).sum() > 20 and (nrm[:, 1] < 0).sum() > 20
    robot = cell.robot
    ok = []
    for x, n in zip(pts, nrm, strict=True):
        toward = -x * np.array([1.0, 1.0, 0.0])
        toward /= np.linalg.norm(toward)
        found = False
        for d in (n, (np.cos(0.35) * n + np.sin(0.35) * toward)):
            T0 = _look_at(x + 0.4 * d / np.linalg.norm(d), x)
            for roll in np.linspace(0.0, 2 * np.pi, 6, endpoint=False):
                Rz = np.eye(4)
                Rz[:2, :2] = [[np.cos(roll), -np.sin(roll)], [np.sin(roll), np.cos(roll)]]
                if any(cell.is_valid(q) for q in robot.ik(T0 @ Rz)):
                    found = True
                    break
            if found:
                break
        ok.append(found)
    assert np.mean(ok) >= 0.85
