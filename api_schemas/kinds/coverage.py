"""``coverage``: choose the camera poses (view planning) for a part in a cell."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.coverage import CoverageOptionsModel, CoverageResultModel
from api_schemas.kinds._base import JobRequestBase
from api_schemas.parts import PartRef

__all__ = ["REQUEST", "RESULT", "CoverageJobRequest", "CoverageResultModel"]


class CoverageJobRequest(JobRequestBase):
    """`kind = coverage`: choose the camera poses (view planning) for a part in a cell."""

    kind: Literal["coverage"]
    part: PartRef
    options: CoverageOptionsModel = Field(default_factory=CoverageOptionsModel)


# The stage's own result model (api_schemas.coverage) is the kind's result.
REQUEST, RESULT = CoverageJobRequest, CoverageResultModel
