"""The selected viewpoints as CSV: pose (position, quaternion w x y z), joints, quality."""

from __future__ import annotations

from planning.coverage import CoverageResult
from planning.robot.poses import pose_to_schema

__all__ = ["viewpoints_csv"]

_HEAD = (
    "index,x_m,y_m,z_m,qw,qx,qy,qz,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,faces,mean_emissivity"
)


def viewpoints_csv(result: CoverageResult) -> str:
    """One row per viewpoint, in selection order."""
    rows = [_HEAD]
    for i, v in enumerate(result.viewpoints):
        m = v.to_schema()
        pose = pose_to_schema(v.pose)
        cols = [*pose.position, *pose.quaternion_wxyz, *m.q]
        rows.append(
            f"{i},"
            + ",".join(f"{c:.9g}" for c in cols)
            + f",{m.seen_face_count},{m.mean_emissivity:.6g}"
        )
    return "\n".join(rows) + "\n"
