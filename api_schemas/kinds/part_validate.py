"""``part_validate``: the background validation of a large part upload."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen

__all__ = ["REQUEST", "RESULT", "PartValidateJobRequest", "PartValidateResultModel"]


class PartValidateJobRequest(Frozen):
    """`kind = part_validate`: validate (and orient) an uploaded part; submitted by
    `POST /v1/parts` for files above THERMOPLAN_PART_INLINE_MAX_BYTES (or again by a client)."""

    kind: Literal["part_validate"]
    part_id: str = Field(pattern=r"^[0-9a-f]{64}$", description="The uploaded part (sha256).")
    webhook_url: str | None = Field(
        default=None,
        max_length=2048,
        pattern=r"^https?://",
        description="Called with a signed `job.completed` event when the check ends.",
    )


class PartValidateResultModel(Frozen):
    """The outcome, also written to the part resource (`GET /v1/parts/{id}`)."""

    kind: Literal["part_validate"] = "part_validate"
    part_id: str
    n_faces: int = Field(description="Triangles after vertex merging.")
    warnings: list[str] = Field(description="Non-fatal findings of the validation.")


REQUEST, RESULT = PartValidateJobRequest, PartValidateResultModel
