"""The cell's collision world: known touching / free configurations and distances."""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np
import pytest
import trimesh

from api_schemas.robot import BoxModel, CellSpecModel
from planning.cell import (
    EXCLUDED_LINK_PAIRS,
    SELF_COLLISION_LINK_PAIRS,
    build_cell,
    default_part_pose,
)
from planning.errors import CellError
from planning.robot import load_robot


@dataclass(frozen=True)
class BoxPart:
    """Test double with the attributes of planning.parts.Part (a 0.2 m cube)."""

    name: str
    mesh: trimesh.Trimesh
    face_labels: np.ndarray
    label_names: tuple[str, ...]
    face_thickness_m: np.ndarray


def _box_part(size: float = 0.2) -> BoxPart:
    mesh = trimesh.creation.box(extents=(size, size, size))
    n = len(mesh.faces)
    return BoxPart("cube", mesh, np.zeros(n, int), ("cube",), np.full(n, 0.003))


@pytest.fixture(scope="module")
def robot():
    return load_robot("kr16_2")


@pytest.fixture(scope="module")
def cell(robot):
    return build_cell(robot, _box_part())


def _deg(*a: float) -> np.ndarray:
    return np.radians(a)


def test_default_part_pose_rests_on_fixture(cell):
    spec = CellSpecModel()
    T = default_part_pose(_box_part(), spec)
    # Cube of 0.2 m: origin above the fixture centre, bottom face on the fixture top (0.575 m).
    np.testing.assert_allclose(T[:3, 3], [1.1, 0.0, 0.575 + 0.1], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)  # yaw = pi
    np.testing.assert_allclose(cell.part_pose, T)
    np.testing.assert_allclose(cell.world_mesh_of_part().bounds[0], [1.0, -0.1, 0.575], atol=1e-12)


def test_home_is_free(robot, cell):
    assert cell.is_valid(robot.home)
    assert cell.min_distance(robot.home) > cell.spec.clearance_m
    assert cell.collisions(robot.home) == []


def test_tool_pushed_into_table_collides(robot, cell):
    # Camera 0.1 m below the table top (table: x 0.8..1.4, y +-0.3, z 0..0.3), looking down.
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]
    T[:3, 3] = [1.0, 0.25, 0.2]
    sols = robot.ik(T)
    assert sols
    for q in sols:
        assert not cell.is_valid(q)
        assert ("tool_camera", "table") in cell.collisions(q)
        assert cell.min_distance(q) <= 0.0


def _world_hull(robot, prim, q):
    T = robot.link_poses(q)[prim.link] @ prim.link_from_shape
    return prim.hull.raw_vertices @ T[:3, :3].T + T[:3, 3]


def _hulls_intersect(A: np.ndarray, B: np.ndarray) -> bool:
    """Independent oracle (no fcl): conv(A) and conv(B) share a point iff the LP
    sum(l_i a_i) = sum(m_j b_j), sum(l) = sum(m) = 1, l, m >= 0 is feasible."""
    from scipy.optimize import linprog

    na, nb = len(A), len(B)
    eq = np.zeros((5, na + nb))
    eq[:3, :na], eq[:3, na:] = A.T, -B.T
    eq[3, :na] = eq[4, na:] = 1.0
    res = linprog(np.zeros(na + nb), A_eq=eq, b_eq=[0, 0, 0, 1, 1], bounds=(0, None))
    return bool(res.status == 0)


def test_wrist_folded_into_the_carousel_self_collides(robot, cell):
    # A2 = -120, A3 = 154, A5 = 90: the forearm folds back over the upper arm and the wrist
    # housing (link_5 hull) swings into the carousel (link_1 hull); the LP oracle agrees.
    q = _deg(0, -120, 154, 0, 90, 0)
    prims = {p.name: p for p in cell._w.prims}
    assert _hulls_intersect(
        _world_hull(robot, prims["link_1_0"], q), _world_hull(robot, prims["link_5_0"], q)
    )
    assert ("link_1_0", "link_5_0") in cell.collisions(q)
    assert not cell.is_valid(q)
    assert cell.min_distance(q) <= 0.0
    # at home no checked pair of hulls touches, by the same oracle
    for a, b in cell._w.self_pairs:
        pa, pb = cell._w.prims[a], cell._w.prims[b]
        if pa.hull is not None and pb.hull is not None:
            assert not _hulls_intersect(
                _world_hull(robot, pa, robot.home), _world_hull(robot, pb, robot.home)
            )


def test_link_hulls_are_the_packaged_meshes_with_the_clearance(robot, cell):
    """Each arm link is its ROS-Industrial hull: raw vertices = the STL's hull vertices (link
    frame), the inflated hull holds the raw one grown by the clearance in every direction."""
    c = cell.spec.clearance_m
    for shape in robot.collision_shapes:
        prim = next(p for p in cell._w.prims if p.name == shape.name)
        mesh = trimesh.load(shape.mesh_path, force="mesh")
        raw = prim.hull.raw_vertices + prim.link_from_shape[:3, 3]  # link frame (no rotation)
        np.testing.assert_allclose(
            np.sort(raw, axis=0), np.sort(np.asarray(mesh.convex_hull.vertices), axis=0), atol=1e-9
        )
        dirs = np.random.default_rng(1).normal(size=(200, 3))
        dirs /= np.linalg.norm(dirs, axis=1)[:, None]
        support_raw = (prim.hull.raw_vertices @ dirs.T).max(axis=0)
        support_inf = (prim.hull.inflated_vertices @ dirs.T).max(axis=0)
        assert np.all(support_inf >= support_raw + c - 1e-9)  # contains raw + ball(c)
        assert np.all(support_inf <= support_raw + np.sqrt(3) * c + 1e-9)  # and not much more
        # the covering spheres hold every inflated vertex
        d = np.linalg.norm(prim.hull.inflated_vertices[:, None] - prim.spheres[None], axis=2)
        assert np.all(np.min(d - prim.sphere_radii[None], axis=1) <= 1e-9)


def test_joint_limits_enforced(robot, cell):
    q = robot.home.copy()
    q[3] = robot.limits.upper[3] + 1e-6  # A4 past +350 deg: the geometry itself is free
    assert not cell.is_valid(q)
    assert not cell.is_valid_many(q[None])[0]
    assert cell.collisions(q) == []  # diagnostics pose the robot regardless of limits
    assert not cell.is_valid(np.full(6, np.nan))
    with pytest.raises(CellError, match=r"shape \(6,\)"):
        cell.is_valid(np.zeros(7))
    with pytest.raises(CellError, match="qs"):
        cell.is_valid_many(np.zeros((3, 5)))


def _probe_cell(robot, face_y: float):
    """Cell with a 0.2 x 0.1 x 0.2 m probe box whose near face is at y = face_y (< 0)."""
    spec = CellSpecModel(
        keep_out=(
            BoxModel(name="probe", centre_m=(0.0, face_y - 0.05, 0.64), size_m=(0.2, 0.1, 0.2)),
        )
    )
    return build_cell(robot, _box_part(), spec=spec)


def test_min_distance_to_box_hand_computed(robot, cell):
    # A1 = 90 deg: the arm points straight along -y, the flange at z = 0.64.
    q = _deg(90, 0, 0, 0, 0, 0)
    assert cell.min_distance(q) > 0.05  # stretched: nothing near anything
    # The flange is at y = -1.768; the camera box (0.165 m long, centred 0.0975 m out) ends
    # 0.18 m beyond it, at y = -1.948, its front face parallel to the probe face at y = -1.99:
    # distance 0.042 m, nearer than anything else.
    probe = _probe_cell(robot, -1.99)
    assert probe.min_distance(q) == pytest.approx(0.042, abs=1e-6)
    assert probe.is_valid(q)
    # 7 mm away: no contact, but inside the 10 mm clearance.
    near = _probe_cell(robot, -1.955)
    assert near.min_distance(q) == pytest.approx(0.007, abs=1e-6)
    assert not near.is_valid(q)
    assert near.collisions(q) == [("tool_camera", "probe")]
    # With zero clearance the same configuration is valid.
    zero = build_cell(robot, _box_part(), spec=near.spec.model_copy(update={"clearance_m": 0.0}))
    assert zero.is_valid(q)


def test_validity_agrees_with_distance(robot, cell, rng):
    qs = rng.uniform(robot.limits.lower, robot.limits.upper, size=(300, 6))
    valid = cell.is_valid_many(qs)
    assert 0.2 < valid.mean() < 0.95  # the sample exercises both outcomes
    c = cell.spec.clearance_m
    for q, v in zip(qs, valid, strict=True):
        assert v == cell.is_valid(q)
        d = cell.min_distance(q)
        if v:
            assert d > c - 1e-9  # accepted => at least the clearance everywhere
        elif d > math.sqrt(3) * c + 1e-9:
            pytest.fail(f"rejected with distance {d} (box-corner inflation bound sqrt(3)*c)")


def test_excluded_pairs_cannot_collide(robot, cell, rng):
    """Pairs left out 'by construction' keep a positive distance over the joint ranges."""
    w = cell._w
    by_link: dict[int, list] = {}
    for i, p in enumerate(w.prims):
        by_link.setdefault(p.link, []).append(i)
    pairs = [k for k, why in EXCLUDED_LINK_PAIRS.items() if why == "cannot collide by construction"]
    qs = rng.uniform(robot.limits.lower, robot.limits.upper, size=(1500, 6))
    F = robot.link_poses_many(qs)
    Wr_all, Wp_all = cell._w.shape_poses(F[:, :, :3, :3], F[:, :, :3, 3])
    worst = np.inf
    for Wr, Wp in zip(Wr_all, Wp_all, strict=True):
        for la, lb in pairs:
            for a in by_link[la]:
                for b in by_link[lb]:
                    oa, ob = w.prims[a].raw, w.prims[b].raw
                    oa.setTransform(fcl.Transform(Wr[a], Wp[a]))
                    ob.setTransform(fcl.Transform(Wr[b], Wp[b]))
                    d = fcl.distance(oa, ob, fcl.DistanceRequest(), fcl.DistanceResult())
                    worst = min(worst, d)
    # link_5's housing ends 0.148 m from the wrist centre, the tool starts at the flange
    # (0.158 m): ~10 mm for every A6; the elbow (link_3) stays > 0.1 m from the wrist
    assert worst > 0.005
    # And the checked list covers every other non-adjacent pair.
    non_adjacent = {(i, j) for i in range(8) for j in range(i + 2, 8)}
    assert set(SELF_COLLISION_LINK_PAIRS) | set(EXCLUDED_LINK_PAIRS) == non_adjacent


def test_with_part_pose_moves_the_obstacle(robot, cell):
    # Put the cube around the home camera: home becomes invalid, the original cell unchanged.
    T = np.eye(4)
    T[:3, 3] = robot.tcp(robot.home)[:3, 3]
    moved = cell.with_part_pose(T)
    assert not moved.is_valid(robot.home)
    assert any(other == "part" for _, other in moved.collisions(robot.home))
    assert cell.is_valid(robot.home)
    np.testing.assert_allclose(moved.world_mesh_of_part().centroid, T[:3, 3], atol=1e-12)


def test_part_inside_table_is_rejected(robot, cell):
    T = np.eye(4)
    T[:3, 3] = [1.1, 0.2, 0.25]
    with pytest.raises(CellError, match="table"):
        cell.with_part_pose(T)
    with pytest.raises(CellError, match="part_pose"):
        cell.with_part_pose(np.diag([1.0, 1.0, -1.0, 1.0]))


def test_cell_pickles(robot, cell):
    import pickle

    c2 = pickle.loads(pickle.dumps(cell))
    q = _deg(90, 0, 0, 0, 0, 0)
    assert c2.min_distance(q) == pytest.approx(cell.min_distance(q), abs=1e-12)
    np.testing.assert_array_equal(c2.part_pose, cell.part_pose)
