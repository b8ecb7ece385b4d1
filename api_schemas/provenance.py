"""Provenance of a job's cell: the calibration and registration it was built from, and how
well they fit (the residuals travel with every result made from them)."""

from __future__ import annotations

from pydantic import Field

from api_schemas.common import Frozen
from api_schemas.robot import PartRegistrationModel, ToolCalibrationModel

__all__ = [
    "DEFAULT_ROTATION_SIGMA_RAD",
    "DEFAULT_TRANSLATION_SIGMA_M",
    "CameraProvenanceModel",
    "PoseUncertaintyModel",
    "ProvenanceModel",
]


class CameraProvenanceModel(Frozen):
    """The intrinsics calibration a job's camera came from (``calibration_job_id``)."""

    job_id: str = Field(description="The calibration job.")
    reprojection_rms_px: float = Field(ge=0, description="Its RMS reprojection error, px.")


class ProvenanceModel(Frozen):
    """What a job's cell and camera came from. Absent from a result: the default cell and
    camera, nothing measured."""

    cell_id: str | None = Field(default=None, description="The stored cell the job used.")
    camera: CameraProvenanceModel | None = Field(
        default=None, description="The calibration of the camera; null = not calibrated."
    )
    tool_calibration: ToolCalibrationModel | None = Field(
        default=None,
        description="The hand-eye calibration of the cell's camera mount (calibration job id, "
        "solver, pairs, rotation/translation RMS in rad/m, intrinsics reprojection RMS in px); "
        "null = the mount as designed.",
    )
    part_registration: PartRegistrationModel | None = Field(
        default=None,
        description="The scan registration that measured the cell's part pose (registration "
        "job id, fitness, rmse_m); null = the part pose as configured.",
    )


# A mount or part pose nobody measured is taken to be within 2 mm / 0.2 deg (RMS): bracket
# assembly and fixture tolerance, twice the 1 mm / 0.1 deg a calibration or registration reaches
# (issue 16's targets), so an unmeasured cell never looks better than a measured one.
DEFAULT_TRANSLATION_SIGMA_M = 2e-3
DEFAULT_ROTATION_SIGMA_RAD = 0.0034906585039886592  # 0.2 deg


class PoseUncertaintyModel(Frozen):
    """RMS error of the camera pose a mapping assumes (mount and part pose combined)."""

    translation_sigma_m: float = Field(ge=0, description="RMS translation error, m.")
    rotation_sigma_rad: float = Field(ge=0, description="RMS rotation error, rad.")
    source: str = Field(
        description="Where the figures come from: 'hand-eye', 'registration', 'default' "
        "(2 mm / 0.2 deg for a term nobody measured), joined with '+'."
    )
