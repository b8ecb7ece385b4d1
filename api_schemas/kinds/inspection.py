"""``inspection``: coverage, sequencing, motion and timing chained."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.inspection import InspectionOptionsModel, InspectionPlanModel
from api_schemas.kinds._base import JobRequestBase
from api_schemas.parts import PartRef

__all__ = ["REQUEST", "RESULT", "InspectionJobRequest", "InspectionPlanModel"]


class InspectionJobRequest(JobRequestBase):
    """`kind = inspection`: coverage, sequencing, motion and timing chained."""

    kind: Literal["inspection"]
    part: PartRef
    options: InspectionOptionsModel = Field(default_factory=InspectionOptionsModel)


# The stage's own result model (api_schemas.inspection) is the kind's result.
REQUEST, RESULT = InspectionJobRequest, InspectionPlanModel
