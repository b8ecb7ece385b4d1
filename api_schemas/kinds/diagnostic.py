"""``diagnostic``: a smoke test of a deployment's workers (progress, cancel, artifacts)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase

__all__ = [
    "REQUEST",
    "RESULT",
    "DiagnosticJobRequest",
    "DiagnosticOptionsModel",
    "DiagnosticResultModel",
]


class DiagnosticOptionsModel(Frozen):
    """Exercises the worker pipeline (progress, cancel, artifacts) without planning anything."""

    duration_s: float = Field(
        default=0.0, ge=0.0, le=60.0, description="Wall time the job takes, s (0..60)."
    )
    steps: int = Field(default=4, ge=1, le=100, description="Progress reports, evenly spread.")
    fail: bool = Field(default=False, description="End with a failure (tests error reporting).")


class DiagnosticJobRequest(JobRequestBase):
    """`kind = diagnostic`: a smoke test of a deployment's workers."""

    kind: Literal["diagnostic"]
    options: DiagnosticOptionsModel = Field(default_factory=DiagnosticOptionsModel)


class DiagnosticResultModel(Frozen):
    """What the diagnostic job did."""

    kind: Literal["diagnostic"] = "diagnostic"
    steps: int = Field(description="Progress reports made.")
    attempt: int = Field(description="Which attempt (1 = first worker to claim the job) ran it.")
    worker_id: str = Field(description="Identity of the worker process that ran it.")


REQUEST, RESULT = DiagnosticJobRequest, DiagnosticResultModel
