"""``inspection``: coverage, sequencing, motion and timing chained."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.inspection import InspectionOptionsModel, InspectionPlanModel
from api_schemas.kinds._base import CalibrationJobId, JobRequestBase
from api_schemas.parts import PartRef
from api_schemas.rules import all_of, not_both

__all__ = ["REQUEST", "RESULT", "InspectionJobRequest", "InspectionPlanModel"]


class InspectionJobRequest(JobRequestBase):
    """`kind = inspection`: coverage, sequencing, motion and timing chained."""

    model_config = ConfigDict(
        json_schema_extra=all_of(
            not_both(("calibration_job_id",), ("options", "coverage", "camera"))
        )
    )

    kind: Literal["inspection"]
    part: PartRef
    options: InspectionOptionsModel = Field(default_factory=InspectionOptionsModel)
    calibration_job_id: CalibrationJobId = None

    @model_validator(mode="after")
    def _one_camera(self) -> InspectionJobRequest:
        if self.calibration_job_id is not None and self.options.coverage.camera is not None:
            raise ValueError(
                "set either options.coverage.camera or calibration_job_id (the calibrated camera), not both"
            )
        return self


# The stage's own result model (api_schemas.inspection) is the kind's result.
REQUEST, RESULT = InspectionJobRequest, InspectionPlanModel
