"""The compiled broad phase against brute-force python-fcl and the NumPy reference."""

from __future__ import annotations

import fcl
import numpy as np
import pytest

from planning.cell import PartDistanceField


@pytest.fixture(scope="module")
def cell(demo_cell):
    return demo_cell  # build_cell(load_robot("kr16_2"), parts.bicycle_frame()), once per worker


def _near_part_configs(cell, rng, n_points: int = 60) -> np.ndarray:
    mesh = cell.world_mesh_of_part()
    pts, fi = mesh.sample(n_points, return_index=True, seed=3)
    out = []
    for x, n in zip(pts, mesh.face_normals[fi], strict=True):
        cam = x + rng.uniform(0.05, 0.5) * n  # down to 5 cm: some touch, most do not
        z = (x - cam) / np.linalg.norm(x - cam)
        up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        xa = np.cross(z, up)
        xa /= np.linalg.norm(xa)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([xa, np.cross(z, xa), z])
        T[:3, 3] = cam
        out.extend(cell.robot.ik(T))
    return np.array(out)


def test_validity_equals_brute_force(cell, rng):
    r = cell.robot
    qs = np.vstack(
        [rng.uniform(r.limits.lower, r.limits.upper, size=(300, 6)), _near_part_configs(cell, rng)]
    )
    fast = cell.is_valid_many(qs)
    brute = np.array([cell.is_valid_exhaustive(q) for q in qs])
    np.testing.assert_array_equal(fast, brute)
    np.testing.assert_array_equal([cell.is_valid(q) for q in qs], brute)
    assert 0.2 < brute.mean() < 0.9  # both outcomes are exercised


def test_kernel_poses_and_masks_match_numpy_reference(cell, rng):
    r = cell.robot
    for q in rng.uniform(r.limits.lower, r.limits.upper, size=(50, 6)):
        cell._kernel(q)
        Wr, Wp = cell._w.shape_poses(*r.link_frames(q))
        np.testing.assert_allclose(cell._Wr, Wr, atol=1e-12)
        np.testing.assert_allclose(cell._Wp, Wp, atol=1e-12)
        _, ext, slf = cell._candidates(Wr, Wp)
        # The sphere / distance-field stage only removes AABB candidates, never adds any.
        assert not np.any(cell._ext & ~ext)
        assert not np.any(cell._slf & ~slf)


def test_distance_field_is_a_lower_bound(cell, rng):
    mesh = cell.part.mesh
    field = PartDistanceField(mesh)
    lo, hi = mesh.bounds
    pts = rng.uniform(lo - 0.1, hi + 0.1, size=(300, 3))
    probe = fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform())
    part = fcl.CollisionObject(cell._pg.bvh, fcl.Transform())
    exact = []
    for p in pts:
        probe.setTranslation(p)
        exact.append(fcl.distance(probe, part, fcl.DistanceRequest(), fcl.DistanceResult()))
    exact_arr = np.maximum(np.array(exact), 0.0)  # inside the thin walls counts as 0
    lb = field.lower_bound(pts)
    assert np.all(lb <= exact_arr + 1e-9)
    # ...and a useful one: within (sqrt(3) + 1/2) h + h of the truth where it is positive.
    far = exact_arr > 0.05
    assert np.all(exact_arr[far] - lb[far] < 0.04 + 1e-9)
