"""``coverage``: choose the camera poses (view planning) for a part in a cell."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.coverage import CoverageOptionsModel, CoverageResultModel
from api_schemas.kinds._base import CalibrationJobId, JobRequestBase
from api_schemas.parts import PartRef
from api_schemas.rules import all_of, not_both

__all__ = ["REQUEST", "RESULT", "CoverageJobRequest", "CoverageResultModel"]


class CoverageJobRequest(JobRequestBase):
    """`kind = coverage`: choose the camera poses (view planning) for a part in a cell."""

    model_config = ConfigDict(
        json_schema_extra=all_of(not_both(("calibration_job_id",), ("options", "camera")))
    )

    kind: Literal["coverage"]
    part: PartRef
    options: CoverageOptionsModel = Field(default_factory=CoverageOptionsModel)
    calibration_job_id: CalibrationJobId = None

    @model_validator(mode="after")
    def _one_camera(self) -> CoverageJobRequest:
        if self.calibration_job_id is not None and self.options.camera is not None:
            raise ValueError(
                "set either options.camera or calibration_job_id (the calibrated camera), not both"
            )
        return self


# The stage's own result model (api_schemas.coverage) is the kind's result.
REQUEST, RESULT = CoverageJobRequest, CoverageResultModel
