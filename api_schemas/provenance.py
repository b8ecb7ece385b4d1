"""Provenance of a job's cell: the calibration and registration it was built from, and how
well they fit (the residuals travel with every result made from them)."""

from __future__ import annotations

from pydantic import Field

from api_schemas.common import Frozen
from api_schemas.robot import PartRegistrationModel, ToolCalibrationModel

__all__ = ["ProvenanceModel"]


class ProvenanceModel(Frozen):
    """What a job's cell came from. Absent from a result: the default cell, nothing measured."""

    cell_id: str = Field(description="The stored cell the job used.")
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
