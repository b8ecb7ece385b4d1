"""The planner takes the API's cell layout (api_schemas.robot.CellSpecModel) as it is."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from pydantic import ValidationError

from api_schemas.robot import BoxModel, CellSpecModel
from planning.cell import box_bounds, cell_boxes, default_part_pose, support_point_m
from planning.parts import Part
from planning.robot.poses import pose_to_schema


def _cube_part() -> Part:
    mesh = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    n = len(mesh.faces)
    return Part("cube", mesh, np.zeros(n, np.int64), ("cube",), np.full(n, 0.003))


def test_json_round_trip_keeps_the_placement():
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [1.2, 0.1, 0.7]
    spec = CellSpecModel(
        keep_out=(BoxModel(name="wall", centre_m=(0.0, 2.0, 1.0), size_m=(4.0, 0.1, 2.0)),),
        clearance_m=0.02,
        part_pose=pose_to_schema(T),
    )
    back = CellSpecModel.model_validate_json(spec.model_dump_json())
    assert back == spec and hash(back) == hash(spec)  # frozen and hashable (a cache key)
    np.testing.assert_allclose(default_part_pose(_cube_part(), back), T, atol=1e-12)


def test_geometry_helpers_by_hand():
    spec = CellSpecModel()
    lo, hi = box_bounds(spec.fixture)
    np.testing.assert_allclose(lo, [1.075, -0.025, 0.3])
    np.testing.assert_allclose(hi, [1.125, 0.025, 0.575])
    np.testing.assert_allclose(support_point_m(spec), [1.1, 0.0, 0.575])
    assert [b.name for b in cell_boxes(spec)] == [
        "table",
        "fixture",
        "controller_cabinet",
        "rear_fence",
    ]
    # Default placement: the part turned by pi about z, its lowest vertex on the fixture top.
    T = default_part_pose(_cube_part(), spec)
    np.testing.assert_allclose(T[:3, 3], [1.1, 0.0, 0.575 + 0.05], atol=1e-12)
    np.testing.assert_allclose(T[:2, :2], [[-1, 0], [0, -1]], atol=1e-12)
    assert spec.part_yaw_rad == pytest.approx(math.pi)


@pytest.mark.parametrize(
    ("layout", "field"),
    [
        ({"clearance_m": -0.01}, "clearance_m"),
        ({"part_yaw_rad": float("nan")}, "part_yaw_rad"),
        ({"keep_out": [{"name": "b", "centre_m": [0, 0, 0], "size_m": [1, 0, 1]}]}, "size_m"),
        (
            {"keep_out": [{"name": "b", "centre_m": [0, float("inf"), 0], "size_m": [1, 1, 1]}]},
            "centre_m",
        ),
        ({"keep_out": [{"name": "table", "centre_m": [0, 0, 0], "size_m": [1, 1, 1]}]}, "unique"),
    ],
)
def test_bad_layouts_name_the_field(layout, field):
    with pytest.raises(ValidationError, match=field):
        CellSpecModel.model_validate(layout)
