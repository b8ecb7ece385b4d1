"""Job (long-running operation, Google AIP-151) requests, states, progress and events.

A job request is ``{"kind": ..., "part": {"demo": ...} | {"part_id": ...}, "options": ...}``;
each kind has its own request model here (a discriminated union on ``kind`` is assembled by
the service from the kinds it has registered), with the options model of the stage owner.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any, Literal

from pydantic import Field

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.common import Frozen, Problem
from api_schemas.coverage import CoverageOptionsModel
from api_schemas.inspection import InspectionOptionsModel
from api_schemas.motion import DwellModel, MotionOptionsModel, TimingOptionsModel
from api_schemas.thermal import SimulationSpecModel, ThermogramSummaryModel
from api_schemas.webhooks import WebhookStatus

__all__ = [
    "AnalysisJobRequest",
    "CoverageJobRequest",
    "DemoPartRef",
    "DiagnosticJobRequest",
    "DiagnosticOptionsModel",
    "DiagnosticResultModel",
    "InspectionJobRequest",
    "Job",
    "JobCompletedEvent",
    "JobPage",
    "JobProgress",
    "JobState",
    "MotionJobRequest",
    "PartCheckJobRequest",
    "PartCheckOptionsModel",
    "PartCheckResultModel",
    "PartRef",
    "SequenceJobRequest",
    "SequenceOptionsModel",
    "SequenceResultModel",
    "SimulationJobRequest",
    "SimulationResultModel",
    "StoredPartRef",
    "TimingJobRequest",
    "TimingResultModel",
]

JOB_ID_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"


class JobState(StrEnum):
    """Lifecycle: queued -> running -> succeeded | failed | cancelled (the last three are final)."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"


class DemoPartRef(Frozen):
    """One of the built-in demo parts."""

    demo: Literal["bicycle-frame", "plate", "tube"] = Field(
        description="Built-in procedural part: bicycle-frame (CFRP frame), plate (0.3 x 0.2 m), tube."
    )


class StoredPartRef(Frozen):
    """A part uploaded with ``POST /v1/parts``."""

    part_id: str = Field(
        pattern=r"^[0-9a-f]{64}$", description="sha256 (hex) of the uploaded mesh file."
    )


PartRef = DemoPartRef | StoredPartRef


class _JobRequestBase(Frozen):
    webhook_url: str | None = Field(
        default=None,
        max_length=2048,
        pattern=r"^https?://",
        description="Called with a signed `job.completed` event (Standard Webhooks) when the job ends.",
    )
    cell_id: str | None = Field(
        default=None,
        pattern=JOB_ID_PATTERN,
        description="Cell created with `POST /v1/cells`; the default cell when absent.",
    )


class DiagnosticOptionsModel(Frozen):
    """Exercises the worker pipeline (progress, cancel, artifacts) without planning anything."""

    duration_s: float = Field(
        default=0.0, ge=0.0, le=60.0, description="Wall time the job takes, s (0..60)."
    )
    steps: int = Field(default=4, ge=1, le=100, description="Progress reports, evenly spread.")
    fail: bool = Field(default=False, description="End with a failure (tests error reporting).")


class DiagnosticResultModel(Frozen):
    """What the diagnostic job did."""

    steps: int = Field(description="Progress reports made.")
    attempt: int = Field(description="Which attempt (1 = first worker to claim the job) ran it.")
    worker_id: str = Field(description="Identity of the worker process that ran it.")


class DiagnosticJobRequest(_JobRequestBase):
    """`kind = diagnostic`: a smoke test of a deployment's workers."""

    kind: Literal["diagnostic"]
    options: DiagnosticOptionsModel = Field(default_factory=DiagnosticOptionsModel)


class PartCheckOptionsModel(Frozen):
    """Options of the part-check job."""

    sample_points: int = Field(
        default=0,
        ge=0,
        le=100_000,
        description="Surface points to sample (seeded) into the points.csv artifact; 0 = none.",
    )
    seed: int = Field(default=0, ge=0, description="Seed of the surface sampling.")


class PartCheckResultModel(Frozen):
    """Geometry summary of a part: SI units (m, m^2)."""

    name: str
    n_vertices: int
    n_faces: int
    area_m2: float = Field(description="Total surface area, m^2.")
    bounds_m: tuple[tuple[float, float, float], tuple[float, float, float]] = Field(
        description="Axis-aligned bounds (min, max) in the part frame, m."
    )
    watertight: bool
    label_area_m2: dict[str, float] = Field(description="Surface area per face label, m^2.")
    mean_thickness_m: float = Field(description="Area-weighted nominal wall thickness, m.")


class PartCheckJobRequest(_JobRequestBase):
    """`kind = part_check`: load a part and summarise its geometry (fast)."""

    kind: Literal["part_check"]
    part: PartRef
    options: PartCheckOptionsModel = Field(default_factory=PartCheckOptionsModel)


class CoverageJobRequest(_JobRequestBase):
    """`kind = coverage`: choose the camera poses (view planning) for a part in a cell."""

    kind: Literal["coverage"]
    part: PartRef
    options: CoverageOptionsModel = Field(default_factory=CoverageOptionsModel)


_JOB_REF = Field(
    pattern=JOB_ID_PATTERN,
    description="A succeeded `coverage` job whose viewpoints (and part and cell) are used.",
)


class SequenceOptionsModel(Frozen):
    """Options of the viewpoint sequencing (GTSP over IK branches)."""

    time_limit_s: float = Field(default=10.0, gt=0.0, le=600.0, description="Wall-time cap, s.")
    seed: int = Field(default=0, ge=0, description="Seed of every random choice.")


class SequenceJobRequest(_JobRequestBase):
    """`kind = sequence`: order a coverage job's viewpoints and pick one IK branch each."""

    kind: Literal["sequence"]
    coverage_job_id: str = _JOB_REF
    options: SequenceOptionsModel = Field(default_factory=SequenceOptionsModel)


class SequenceResultModel(Frozen):
    """A visiting order from home and back."""

    order: list[int] = Field(description="Viewpoint indices in visiting order (home excluded).")
    branch_index: list[int] = Field(description="IK branch chosen for each visited viewpoint.")
    q_sequence_rad: list[list[float]] = Field(description="Joint configurations visited, rad.")
    cost_s: float = Field(description="Estimated joint travel time home -> ... -> home, s.")
    leg_times_s: list[float] = Field(description="Travel time of each leg, s.")
    method: str = Field(description="Solver that produced the order.")


class MotionJobRequest(_JobRequestBase):
    """`kind = motion`: sequence, plan collision-free transitions and time a coverage job."""

    kind: Literal["motion"]
    coverage_job_id: str = _JOB_REF
    options: MotionOptionsModel = Field(default_factory=MotionOptionsModel)


class TimingJobRequest(_JobRequestBase):
    """`kind = timing`: jerk-limited time parameterisation of joint-space legs (KR 16-2)."""

    kind: Literal["timing"]
    legs_rad: list[list[list[float]]] = Field(
        min_length=1,
        max_length=200,
        description="Legs, each a list of >= 2 joint waypoints (6 values, rad); consecutive legs meet.",
    )
    dwell: DwellModel | None = Field(
        default=None, description="Stand-still after every leg but the last; none when absent."
    )
    options: TimingOptionsModel = Field(default_factory=TimingOptionsModel)
    sample_dt_s: float = Field(
        default=0.012,
        gt=0.0,
        le=1.0,
        description="Sampling period of trajectory.csv, s (RSI 4/12 ms).",
    )


class TimingResultModel(Frozen):
    """Summary of a timed trajectory (samples in the trajectory.csv artifact)."""

    duration_s: float = Field(description="Total duration, s.")
    motion_time_s: float = Field(description="Time moving, s.")
    dwell_time_s: float = Field(description="Time standing still, s.")
    n_segments: int = Field(description="Trajectory segments (motion and dwell).")
    n_samples: int = Field(description="Rows of trajectory.csv.")
    max_abs_velocity_rad_s: list[float] = Field(description="Peak |qd| per joint, rad/s.")


class AnalysisJobRequest(_JobRequestBase):
    """`kind = analysis`: PPT phase, blind frequency and thickness map of a thermogram."""

    kind: Literal["analysis"]
    thermogram_id: str = Field(
        pattern=r"^[0-9a-f]{64}$", description="Thermogram uploaded with `POST /v1/thermograms`."
    )
    options: AnalysisOptionsModel = Field(default_factory=AnalysisOptionsModel)


class SimulationJobRequest(_JobRequestBase):
    """`kind = simulation`: a thermal forward model run (quadrupole, 1-D or 3-D FE)."""

    kind: Literal["simulation"]
    spec: SimulationSpecModel


class SimulationResultModel(Frozen):
    """The simulated record's summary; the record itself is stored as a thermogram."""

    summary: ThermogramSummaryModel
    thermogram_id: str = Field(
        description="sha256 of the stored record (thermogram.npz), usable by analysis jobs."
    )


class InspectionJobRequest(_JobRequestBase):
    """`kind = inspection`: coverage, sequencing, motion and timing chained."""

    kind: Literal["inspection"]
    part: PartRef
    options: InspectionOptionsModel = Field(default_factory=InspectionOptionsModel)


class JobProgress(Frozen):
    """Progress metadata reported by the running stage."""

    stage: str = Field(default="", description="Current stage name.")
    fraction: float = Field(default=0.0, ge=0.0, le=1.0, description="Overall fraction done, 0..1.")
    message: str = Field(default="", description="Human-readable status.")


class Job(Frozen):
    """A job as a long-running operation (AIP-151)."""

    id: str = Field(description="Job identifier.")
    kind: str = Field(description="Job kind (see the request union).")
    state: JobState
    done: bool = Field(description="True once the state is final (succeeded, failed, cancelled).")
    progress: JobProgress
    request: dict[str, Any] = Field(description="The request as accepted (defaults filled in).")
    result: dict[str, Any] | None = Field(
        default=None, description="The kind's result model once succeeded."
    )
    error: Problem | None = Field(default=None, description="RFC 9457 problem once failed.")
    attempt: int = Field(description="How many times a worker has claimed the job.")
    cancel_requested: bool = Field(description="A cancel was requested and not yet honoured.")
    created_at: float = Field(description="Unix time, s.")
    updated_at: float = Field(description="Unix time, s.")
    started_at: float | None = Field(default=None, description="Unix time of the last claim, s.")
    finished_at: float | None = Field(default=None, description="Unix time, s.")
    artifacts: list[str] = Field(description="Names of downloadable artifacts.")
    eta_s: float | None = Field(
        default=None,
        ge=0.0,
        description="Estimated seconds to completion of a running job (elapsed time scaled "
        "by the remaining fraction); null when queued, finished or before the first report.",
    )
    webhook: WebhookStatus | None = Field(
        default=None, description="Delivery of the `job.completed` event; null without webhook_url."
    )


class JobPage(Frozen):
    """A page of jobs, newest first."""

    jobs: list[Job]
    next_page_token: str = Field(description="Opaque token of the next page; empty at the end.")


class JobCompletedEvent(Frozen):
    """Webhook payload (Standard Webhooks: ``webhook-id``, ``-timestamp``, ``-signature``)."""

    type: Literal["job.completed"] = "job.completed"
    timestamp: str = Field(description="ISO 8601 time of the event.")
    data: Job
