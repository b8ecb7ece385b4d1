"""The demo's inspection scenario: the frame's hidden defect and the 3-D FE patches.

The defect is a delamination 0.8 mm under the surface of the down tube's middle, 12 mm in
radius (a typical impact delamination between the first plies of a 2.05 mm wall); it is not
in the Table 2 location's faces, so the Table 2 wall there stays the nominal one. The 3-D
patches sit on the outside of each Table 2 location (20 mm radius: one wall, well inside the
tube, away from the joints), and one more over the delamination (``delamination_patch``): the
gap is then an air layer inside the 3-D laminate and heat flows round its rim, where the 1-D
twin would make each face over it a wall of the defect's depth.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from planning.cell import Cell
from planning.parts import Delamination, Part, defect_faces
from service.errors import TwinError
from service.virtual.twin.camera import Fe3dPatch
from service.virtual.twin.evaluate import TABLE2, location_faces
from thermal.fe3d import AIR_GAP
from thermal.laminate import Layer

__all__ = [
    "DEMO_DEFECT_DEPTH_M",
    "DEMO_DEFECT_GAP",
    "DEMO_DEFECT_RADIUS_M",
    "delamination_patch",
    "demo_defect",
    "table2_patches",
]

DEMO_DEFECT_DEPTH_M = 0.8e-3
DEMO_DEFECT_RADIUS_M = 0.012
# An opened delamination: 50 um of air (the 20 um of a closed one leaves ~8 % of the
# truncated wall's contrast in 1-D, 50 um ~20 %: thermal.fe3d.delamination). An assumption of
# the scenario, stated in the report, not a measured gap.
DEMO_DEFECT_GAP = replace(AIR_GAP, thickness_m=50e-6)
# The patch reaches this far beyond the delamination's rim: the heat's lateral reach along the
# 0-degree fibres in a 16 s record, sqrt(alpha t) with alpha = 6 / 1.41e6 m^2/s, is ~8 mm; its
# rim is adiabatic, so it must lie beyond that.
DEFECT_PATCH_MARGIN_M = 0.01
# along the down tube from its middle towards the bottom bracket: off the Table 2 faces
_DEFECT_OFFSET_M = 0.11


def _axis(part: Part, label: str) -> tuple[np.ndarray, np.ndarray]:
    faces = np.flatnonzero(part.face_labels == part.label_names.index(label))
    c = part.mesh.triangles_center[faces]
    mean = c.mean(axis=0)
    direction = np.linalg.svd(c - mean, full_matrices=False)[2][0]
    return mean, direction


def demo_defect(part: Part) -> Delamination:
    """The hidden delamination of the demo frame (part frame), on the down tube's upper side."""
    mean, direction = _axis(part, "down_tube")
    if direction[2] > 0:  # towards the bottom bracket = downwards along the tube
        direction = -direction
    target = mean + _DEFECT_OFFSET_M * direction + np.array([0.0, 0.0, 0.05])
    faces = np.flatnonzero(part.face_labels == part.label_names.index("down_tube"))
    # the down-tube face nearest a point above the axis: on the side a camera above sees
    k = faces[np.argmin(np.linalg.norm(part.mesh.triangles_center[faces] - target, axis=1))]
    centre = part.mesh.triangles_center[k]
    return Delamination(
        "down_tube",
        (float(centre[0]), float(centre[1]), float(centre[2])),
        DEMO_DEFECT_RADIUS_M,
        DEMO_DEFECT_DEPTH_M,
    )


def table2_patches(part: Part, cell: Cell, radius_m: float = 0.02) -> tuple[Fe3dPatch, ...]:
    """A 3-D patch at each Table 2 location: on its tube only (one wall), on the side that faces
    the robot and up (where the views and the lamp come from)."""
    world = cell.world_mesh_of_part()
    centres, normals = world.triangles_center, world.face_normals
    robot_side = -centres.mean(axis=0)
    robot_side[2] = 0.0
    towards = robot_side / np.linalg.norm(robot_side) + np.array([0.0, 0.0, 1.0])
    towards /= np.linalg.norm(towards)
    out = []
    for loc in TABLE2:
        faces = location_faces(part, loc)
        label = part.label_names.index(loc.tube)
        others = np.flatnonzero(part.face_labels != label)
        # each face's nearest face of another tube (a k-d tree: the brute-force distances
        # were 52 s of the full demo's twin set-up), its distance computed as before
        _, nearest = cKDTree(centres[others]).query(centres[faces])
        near_other = np.linalg.norm(centres[others[nearest]] - centres[faces], axis=1)
        ok = faces[near_other > radius_m + 0.005]
        if ok.size == 0:
            raise TwinError(f"no single-tube patch of {radius_m} m at {loc.tube} {loc.where}")
        best = ok[int(np.argmax(normals[ok] @ towards))]
        c = centres[best]
        out.append(Fe3dPatch((float(c[0]), float(c[1]), float(c[2])), radius_m))
    return tuple(out)


def delamination_patch(
    part: Part,
    cell: Cell,
    defect: Delamination,
    gap: Layer = DEMO_DEFECT_GAP,
    margin_m: float = DEFECT_PATCH_MARGIN_M,
) -> Fe3dPatch:
    """The 3-D patch over ``defect`` (world frame): its faces, ``margin_m`` beyond its rim,
    solved on the nominal wall with ``gap`` at the defect's depth under the defect's faces."""
    faces = np.flatnonzero(defect_faces(part, [defect]))
    if faces.size == 0:
        raise TwinError(f"the delamination at {defect.centre_m} covers no face of the part")
    near = faces[
        np.argmin(np.linalg.norm(part.mesh.triangles_center[faces] - defect.centre_m, axis=1))
    ]
    c = cell.world_mesh_of_part().triangles_center[near]
    return Fe3dPatch(
        (float(c[0]), float(c[1]), float(c[2])),
        defect.radius_m + margin_m,
        defect_faces=tuple(int(f) for f in faces),
        defect_depth_m=defect.depth_m,
        defect_gap=gap,
    )
