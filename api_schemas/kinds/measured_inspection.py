"""``measured_inspection``: the whole measured inspection of a part, ending in a verdict.

Plan, execute (the RSI controller simulator; the digital twin records every view), analyse,
map onto the mesh and judge the acceptance criteria: ``thermoplan demo``'s pipeline as a job.
OPC UA's work master ``Inspection`` runs this kind.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase
from api_schemas.parts import StoredPartRef
from api_schemas.rules import all_of, given
from api_schemas.traceability import TraceModel
from api_schemas.verdict import AcceptanceCriteriaModel, VerdictModel

__all__ = [
    "REQUEST",
    "RESULT",
    "MeasuredInspectionFiguresModel",
    "MeasuredInspectionJobRequest",
    "MeasuredInspectionResultModel",
]

# A stored part (an object) needs its nominal wall and takes no frame-only step; the frame
# (the string, or no part: its default) states its walls itself.
_STORED_PART = {
    "if": {"required": ["part"], "properties": {"part": {"type": "object"}}},
    "then": {
        "allOf": [given("nominal_wall_m")],
        "properties": {"twin_defect": {"not": {"const": True}}, "femu": {"not": {"const": True}}},
    },
    "else": {"properties": {"nominal_wall_m": {"type": "null"}}},
}


class MeasuredInspectionJobRequest(JobRequestBase):
    """`kind = measured_inspection`: plan, execute, analyse, map and judge one part."""

    model_config = ConfigDict(json_schema_extra=all_of(_STORED_PART))

    kind: Literal["measured_inspection"]
    part: Literal["bicycle-frame"] | StoredPartRef = Field(
        default="bicycle-frame",
        description="The part: 'bicycle-frame' (the demo CFRP frame: the FEMU sequence design, "
        "the laminate fit and the hidden delamination are the frame's), or a part uploaded "
        "with POST /v1/parts (recorded with the paper's sequence and laminate, sound).",
    )
    nominal_wall_m: float | None = Field(
        default=None,
        gt=0.0,
        le=0.05,
        description="The nominal wall of every face of a stored part, m (an uploaded mesh "
        "states none): the twin's wall and the verdict's reference. Required with a stored "
        "part; not with the frame (its CAD states its walls).",
    )
    twin_defect: bool = Field(
        default=True,
        description="The digital twin's frame hides the demo delamination (on the down tube); "
        "false: a sound frame. The frame only (a stored part: false, its default).",
    )
    criteria: AcceptanceCriteriaModel = Field(
        default_factory=AcceptanceCriteriaModel,
        description="Acceptance criteria judged on the mapped result (defaults stated).",
    )
    quick: bool = Field(
        default=False,
        description="Coarse fidelity (few candidates, at most 12 views, coarse twin): seconds "
        "to minutes instead of a quarter of an hour; what the tests run.",
    )
    femu: bool = Field(
        default=True,
        description="Design the sequence and fit the laminate with FEMU (else the paper's). "
        "The frame only (a stored part: false, its default).",
    )
    seed: int = Field(default=0, ge=0, description="Seed of every random choice.")
    # the twin records in its own cell (the demo's fixture and robot): a stored cell is not
    # used, so naming one is refused at submit instead of being silently ignored
    cell_id: None = Field(
        default=None,
        description="Not accepted: the inspection runs in the digital twin's demo cell.",
    )

    @model_validator(mode="before")
    @classmethod
    def _stored_part(cls, data: Any) -> Any:
        """A stored part: no frame-only step (their defaults become false), a nominal wall."""
        if not isinstance(data, dict) or not isinstance(data.get("part"), dict):
            return data
        for name in ("twin_defect", "femu"):
            if data.get(name) is True:
                raise ValueError(f"{name}: the demo frame's only; a stored part takes false")
        if data.get("nominal_wall_m") is None:
            raise ValueError("nominal_wall_m: required with a stored part (its mesh states none)")
        return {**data, "twin_defect": False, "femu": False}

    @model_validator(mode="after")
    def _frame_wall(self) -> MeasuredInspectionJobRequest:
        if self.part == "bicycle-frame" and self.nominal_wall_m is not None:
            raise ValueError("nominal_wall_m: the frame's CAD states its walls; give none")
        return self


class MeasuredInspectionFiguresModel(Frozen):
    """Headline figures of the inspection (the rest is in the summary.json artifact)."""

    viewpoints: int
    area_coverage: float = Field(description="Planned area coverage, 0..1.")
    cycle_time_s: float = Field(description="Planned cycle time, s.")
    measured_face_fraction: float = Field(description="Faces with a resolved wall, 0..1.")
    defect_called_area_m2: float = Field(description="Area called defect, m^2.")


class MeasuredInspectionResultModel(Frozen):
    """The verdict on the part, its figures and what made them."""

    kind: Literal["measured_inspection"] = "measured_inspection"
    verdict: VerdictModel
    figures: MeasuredInspectionFiguresModel
    trace: TraceModel


REQUEST, RESULT = MeasuredInspectionJobRequest, MeasuredInspectionResultModel
