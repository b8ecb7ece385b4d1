"""Shared collision data of a robot + cell spec, and of a part (independent of its pose).

Broad phase (vectorised NumPy, one configuration or a batch): world poses of every robot
primitive from the link frames, their exact world AABBs (boxes: |R| h; cylinders:
|a| (L/2) + r sqrt(1 - a^2) per axis, a = the cylinder axis), then
- the floor test, exact from the AABB's lowest point (so no narrow phase for it);
- AABB overlap with the table / fixture / keep-out boxes and the part's world AABB;
- AABB overlap of the self-collision primitive pairs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh

from api_schemas.robot import BoxModel, CellSpecModel
from planning.cell.distance_field import PartDistanceField
from planning.cell.geometry import Primitive, box_object, mesh_bvh, robot_primitives
from planning.cell.spec import box_bounds, cell_boxes
from planning.robot import Robot

__all__ = ["EXCLUDED_LINK_PAIRS", "SELF_COLLISION_LINK_PAIRS", "PartGeometry", "World"]

# Link indices follow Robot.link_names: 0 base, 1..6 link_1..link_6, 7 tool (on the flange).
# Self-collision is checked for every non-adjacent pair except those in EXCLUDED_LINK_PAIRS.
SELF_COLLISION_LINK_PAIRS = (
    (0, 2), (0, 3), (0, 4), (0, 5), (0, 6), (0, 7),
    (1, 3), (1, 4), (1, 5), (1, 6), (1, 7),
    (2, 4), (2, 5), (2, 6), (2, 7),
    (3, 7), (4, 7),
)  # fmt: skip
# Non-adjacent pairs left out, and why (distances of the ROS-Industrial hulls, sampled over
# the joint ranges by a test):
EXCLUDED_LINK_PAIRS = {
    # The elbow housing (link_3 hull) ends 0.40 m from A3, the wrist hulls stay > 0.14 m from
    # it for every A4, A5.
    (3, 5): "cannot collide by construction",
    (3, 6): "cannot collide by construction",
    # Flange disc vs forearm at A5 near +-130 deg: the real wrist is shaped so that the whole A5
    # range is usable (the convex hulls come within ~16 mm), so this pair is not checked.
    (4, 6): "wrist internal: the A5 limit keeps the real flange off the forearm",
    # The wrist housing hull ends 0.148 m from the wrist centre, the tool boxes start at the
    # flange (0.158 m): ~10 mm apart whatever A6 does.
    (5, 7): "cannot collide by construction",
}

_FLOOR_SIZE = 20.0  # m, square floor slab (for distances); its top face is the floor plane
_FLOOR_THICKNESS = 0.1


class World:
    """Robot primitives (inflated by the clearance) and the static boxes of a spec."""

    def __init__(self, robot: Robot, spec: CellSpecModel) -> None:
        self.prims: list[Primitive] = robot_primitives(robot, spec.clearance_m)
        P = self.prims
        self.link = np.array([p.link for p in P])
        self.R_ls = np.array([p.link_from_shape[:3, :3] for p in P])
        self.p_ls = np.array([p.link_from_shape[:3, 3] for p in P])
        self.half = np.array([p.half_extent for p in P])
        self.moving = self.link > 0
        self.cyl = np.array([i for i, p in enumerate(P) if p.kind == "cylinder"], dtype=int)
        self.cyl_r = self.half[self.cyl, 0]
        self.cyl_hl = self.half[self.cyl, 2]
        # Covering spheres, grouped by primitive (offsets for np.minimum.reduceat).
        self.sph_prim = np.concatenate(
            [np.full(len(p.spheres), i, dtype=np.int64) for i, p in enumerate(P)]
        )
        self.sph_local = np.concatenate([p.spheres for p in P])
        self.sph_r = np.concatenate([p.sphere_radii for p in P])
        self.sph_start = np.searchsorted(self.sph_prim, np.arange(len(P)))
        self.sph_offsets = np.append(self.sph_start, len(self.sph_prim)).astype(np.int64)
        self.floor_z = spec.floor_z_m
        floor = BoxModel(
            name="floor",
            centre_m=(0.0, 0.0, spec.floor_z_m - _FLOOR_THICKNESS / 2),
            size_m=(_FLOOR_SIZE, _FLOOR_SIZE, _FLOOR_THICKNESS),
        )
        self.floor_obj = box_object(floor)
        self.boxes = cell_boxes(spec)
        self.box_objs = [box_object(b) for b in self.boxes]
        bounds = [box_bounds(b) for b in self.boxes]
        self.box_lo = np.array([lo for lo, _ in bounds]).reshape(-1, 3)
        self.box_hi = np.array([hi for _, hi in bounds]).reshape(-1, 3)
        pairs = set(SELF_COLLISION_LINK_PAIRS)
        idx = [
            (i, j)
            for i, pa in enumerate(P)
            for j, pb in enumerate(P)
            if i < j and (pa.link, pb.link) in pairs
        ]
        self.self_a = np.array([i for i, _ in idx], dtype=np.int64)
        self.self_b = np.array([j for _, j in idx], dtype=np.int64)
        self.self_pairs = idx
        # Flat arrays for the compiled broad phase (planning.cell.kernels).
        chain = robot.chain
        self.k_origins = np.array([j.origin for j in chain.joints], dtype=np.float64)
        self.k_axis_index = np.array([j.axis_index for j in chain.joints], dtype=np.int64)
        self.k_axis_sign = np.array([j.axis_sign for j in chain.joints], dtype=np.float64)
        self.k_flange = np.asarray(chain.flange_origin, dtype=np.float64)
        self.k_lower = np.array(robot.limits.lower, dtype=np.float64)
        self.k_upper = np.array(robot.limits.upper, dtype=np.float64)
        self.k_link = self.link.astype(np.int64)
        self.k_is_cyl = np.array([p.kind == "cylinder" for p in P])
        self.k_R_ls = np.ascontiguousarray(self.R_ls)
        self.k_p_ls = np.ascontiguousarray(self.p_ls)
        self.n_links = len(chain.joints) + 2

    def shape_poses(self, link_R: np.ndarray, link_p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (..., P, 3, 3) and centres (..., P, 3) of every primitive."""
        Rl = link_R[..., self.link, :, :]
        return Rl @ self.R_ls, (Rl @ self.p_ls[:, :, None])[..., 0] + link_p[..., self.link, :]

    def half_widths(self, Wr: np.ndarray, half: np.ndarray) -> np.ndarray:
        """(..., P, 3) exact world AABB half widths of the primitives with local ``half``."""
        hw = (np.abs(Wr) @ half[:, :, None])[..., 0]
        if self.cyl.size:
            a = Wr[..., 2][..., self.cyl, :]  # world direction of each cylinder axis
            r = half[self.cyl, 0][:, None]
            hl = half[self.cyl, 2][:, None]
            hw[..., self.cyl, :] = np.abs(a) * hl + r * np.sqrt(np.clip(1.0 - a * a, 0.0, None))
        return hw


class PartGeometry:
    """The part's BVH and conservative distance field, in the part frame (pose-independent)."""

    def __init__(self, mesh: Any) -> None:
        self.bvh = mesh_bvh(mesh.vertices, mesh.faces)
        self.field = PartDistanceField(mesh)
        self.vertices = np.asarray(mesh.vertices, dtype=np.float64)
        # one vertex per connected surface component: a component with no triangle crossing
        # a link hull's surface is either wholly outside it or wholly inside (this vertex tells)
        labels = trimesh.graph.connected_component_labels(
            mesh.face_adjacency, node_count=len(mesh.faces)
        )
        _, first = np.unique(labels, return_index=True)
        self.component_points = self.vertices[np.asarray(mesh.faces)[first, 0]]
