"""``motion``: sequence, plan collision-free transitions and time a coverage job's views."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.kinds._base import JobRequestBase, job_ref
from api_schemas.motion import MotionOptionsModel, MotionPlanModel

__all__ = ["REQUEST", "RESULT", "MotionJobRequest", "MotionPlanModel"]


class MotionJobRequest(JobRequestBase):
    """`kind = motion`: sequence, plan collision-free transitions and time a coverage job."""

    kind: Literal["motion"]
    coverage_job_id: str = job_ref(
        "A succeeded `coverage` or `inspection` job whose viewpoints (and part and cell) are used."
    )
    options: MotionOptionsModel = Field(default_factory=MotionOptionsModel)


# The stage's own result model (api_schemas.motion) is the kind's result.
REQUEST, RESULT = MotionJobRequest, MotionPlanModel
