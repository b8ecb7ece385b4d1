"""``analysis``: PPT phase, blind frequency and thickness map of an uploaded thermogram."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.analysis import AnalysisOptionsModel, AnalysisResultModel
from api_schemas.kinds._base import JobRequestBase

__all__ = ["REQUEST", "RESULT", "AnalysisJobRequest", "AnalysisResultModel"]


class AnalysisJobRequest(JobRequestBase):
    """`kind = analysis`: PPT phase, blind frequency and thickness map of a thermogram."""

    kind: Literal["analysis"]
    thermogram_id: str = Field(
        pattern=r"^[0-9a-f]{64}$", description="Thermogram uploaded with `POST /v1/thermograms`."
    )
    options: AnalysisOptionsModel = Field(default_factory=AnalysisOptionsModel)


# The stage's own result model (api_schemas.analysis) is the kind's result.
REQUEST, RESULT = AnalysisJobRequest, AnalysisResultModel
