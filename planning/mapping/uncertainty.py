"""Per-face mapping uncertainty: how far a face's mapped value may come from, and the spread
of the value (thickness) that causes over neighbouring faces.

The camera pose a mapping casts from is ``world_from_part @ ... @ flange_from_camera``: a
mount (hand-eye) error and a part-pose (registration) error both move it. Their residuals
(``api_schemas.provenance.ProvenanceModel``) combine in quadrature into one RMS pose error;
a term nobody measured takes the stated default (``DEFAULT_*_SIGMA``). The per-face bound is
``planning.calibration.sensitivity``'s first-order one for the view each face is taken from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from api_schemas.provenance import (
    DEFAULT_ROTATION_SIGMA_RAD,
    DEFAULT_TRANSLATION_SIGMA_M,
    PoseUncertaintyModel,
    ProvenanceModel,
)
from planning.calibration.sensitivity import face_mapping_uncertainty, face_value_uncertainty

__all__ = ["FaceMappingUncertainty", "mapping_uncertainty", "pose_uncertainty"]


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class FaceMappingUncertainty:
    """Per face (F,) float64, NaN where no view sees the face.

    displacement_m : RMS distance on the surface between where a face's value was recorded
        and where it is mapped, m.
    value_spread : the spread of the mapped value that displacement causes (steepest change
        towards a neighbouring face times the displacement, capped by the largest neighbour
        difference), in the unit of the values (m for a thickness).
    pose : the pose uncertainty used.
    """

    displacement_m: np.ndarray
    value_spread: np.ndarray
    pose: PoseUncertaintyModel

    def summary(self) -> dict[str, float | str]:
        """Median / 95th percentile of both over the seen faces, and the pose figures."""
        d = self.displacement_m[np.isfinite(self.displacement_m)]
        v = self.value_spread[np.isfinite(self.value_spread)]
        return {
            "displacement_median_m": float(np.median(d)) if d.size else float("nan"),
            "displacement_p95_m": float(np.percentile(d, 95)) if d.size else float("nan"),
            "value_spread_median": float(np.median(v)) if v.size else float("nan"),
            "value_spread_p95": float(np.percentile(v, 95)) if v.size else float("nan"),
            "translation_sigma_m": self.pose.translation_sigma_m,
            "rotation_sigma_rad": self.pose.rotation_sigma_rad,
            "source": self.pose.source,
        }


def pose_uncertainty(provenance: ProvenanceModel | None) -> PoseUncertaintyModel:
    """RMS camera-pose error of a cell: hand-eye residuals for the mount, the registration's
    RMSE for the part pose (translation only: a fit spread over the whole part), each
    replaced by the default when not measured; combined in quadrature."""
    cal = None if provenance is None else provenance.tool_calibration
    reg = None if provenance is None else provenance.part_registration
    if cal is None:
        mount_t, mount_r, src = DEFAULT_TRANSLATION_SIGMA_M, DEFAULT_ROTATION_SIGMA_RAD, "default"
    else:
        mount_t, mount_r, src = cal.translation_rms_m, cal.rotation_rms_rad, "hand-eye"
    if reg is None:
        part_t, part_r, src2 = DEFAULT_TRANSLATION_SIGMA_M, DEFAULT_ROTATION_SIGMA_RAD, "default"
    else:
        part_t, part_r, src2 = reg.rmse_m, 0.0, "registration"
    return PoseUncertaintyModel(
        translation_sigma_m=float(np.hypot(mount_t, part_t)),
        rotation_sigma_rad=float(np.hypot(mount_r, part_r)),
        source=src if src == src2 else f"{src}+{src2}",
    )


def mapping_uncertainty(
    mesh: trimesh.Trimesh,
    world_from_camera: np.ndarray,
    face_view: np.ndarray,
    face_values: np.ndarray,
    pose: PoseUncertaintyModel,
) -> FaceMappingUncertainty:
    """Per-face mapping uncertainty of a mapped result.

    Parameters
    ----------
    mesh : the part in the world frame (the mesh the views were mapped onto), m.
    world_from_camera : (n_views, 4, 4) float64 poses of the views, m.
    face_view : (F,) int64 view each face was taken from (``MeshMap.face_view``, -1 unseen).
    face_values : (F,) float64 mapped values (e.g. ``MeshMap.face_values``, thickness in m).
    pose : RMS pose error (``pose_uncertainty``).
    """
    disp = face_mapping_uncertainty(
        mesh, world_from_camera, face_view, pose.translation_sigma_m, pose.rotation_sigma_rad
    )
    return FaceMappingUncertainty(disp, face_value_uncertainty(mesh, face_values, disp), pose)
