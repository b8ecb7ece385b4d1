"""``sequence``: order a coverage job's viewpoints and pick one IK branch each (GTSP)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase, job_ref
from api_schemas.provenance import ProvenanceModel

__all__ = ["REQUEST", "RESULT", "SequenceJobRequest", "SequenceOptionsModel", "SequenceResultModel"]


class SequenceOptionsModel(Frozen):
    """Options of the viewpoint sequencing (GTSP over IK branches)."""

    time_limit_s: float = Field(default=10.0, gt=0.0, le=600.0, description="Wall-time cap, s.")
    seed: int = Field(default=0, ge=0, description="Seed of every random choice.")


class SequenceJobRequest(JobRequestBase):
    """`kind = sequence`: order a coverage job's viewpoints and pick one IK branch each."""

    kind: Literal["sequence"]
    coverage_job_id: str = job_ref(
        "A succeeded `coverage` or `inspection` job whose viewpoints (and part and cell) are used."
    )
    options: SequenceOptionsModel = Field(default_factory=SequenceOptionsModel)


class SequenceResultModel(Frozen):
    """A visiting order from home and back."""

    kind: Literal["sequence"] = "sequence"
    order: list[int] = Field(description="Viewpoint indices in visiting order (home excluded).")
    branch_index: list[int] = Field(description="IK branch chosen for each visited viewpoint.")
    q_sequence_rad: list[list[float]] = Field(description="Joint configurations visited, rad.")
    cost_s: float = Field(description="Estimated joint travel time home -> ... -> home, s.")
    leg_times_s: list[float] = Field(description="Travel time of each leg, s.")
    method: str = Field(description="Solver that produced the order.")
    provenance: ProvenanceModel | None = Field(
        default=None,
        description="The calibration and registration of the job's cell, with their residuals "
        "(null: the default cell, nothing calibrated).",
    )


REQUEST, RESULT = SequenceJobRequest, SequenceResultModel
