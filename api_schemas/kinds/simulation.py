"""``simulation``: a thermal forward model run (quadrupole, 1-D or 3-D FE)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase
from api_schemas.thermal import SimulationSpecModel, ThermogramSummaryModel

__all__ = ["REQUEST", "RESULT", "SimulationJobRequest", "SimulationResultModel"]


class SimulationJobRequest(JobRequestBase):
    """`kind = simulation`: a thermal forward model run (quadrupole, 1-D or 3-D FE)."""

    kind: Literal["simulation"]
    spec: SimulationSpecModel


class SimulationResultModel(Frozen):
    """The simulated record's summary; the record itself is stored as a thermogram."""

    kind: Literal["simulation"] = "simulation"
    summary: ThermogramSummaryModel
    thermogram_id: str = Field(
        description="sha256 of the stored record (thermogram.npz), usable by analysis jobs."
    )


REQUEST, RESULT = SimulationJobRequest, SimulationResultModel
