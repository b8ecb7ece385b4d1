"""The one conversion between 4x4 poses and the API ``Pose`` (position, quaternion w x y z)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from api_schemas.common import Pose
from planning.errors import PlanningError

__all__ = ["pose_from_schema", "pose_to_schema"]


def pose_to_schema(T: np.ndarray) -> Pose:
    """(4, 4) ``parent_from_child`` -> ``Pose`` (unit quaternion with w >= 0)."""
    T = np.asarray(T, dtype=np.float64)
    q = Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True)
    if q[0] < 0:  # q and -q are the same rotation: one canonical sign
        q = -q
    return Pose(
        position=(float(T[0, 3]), float(T[1, 3]), float(T[2, 3])),
        quaternion_wxyz=(float(q[0]), float(q[1]), float(q[2]), float(q[3])),
    )


def pose_from_schema(pose: Pose) -> np.ndarray:
    """``Pose`` -> (4, 4) float64; the quaternion is normalised on use."""
    q = np.asarray(pose.quaternion_wxyz, dtype=np.float64)
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-9:
        raise PlanningError(f"pose.quaternion_wxyz: {q.tolist()} is not a usable unit quaternion")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(q / n, scalar_first=True).as_matrix()
    T[:3, 3] = pose.position
    return T
