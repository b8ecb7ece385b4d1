"""``timing``: jerk-limited time parameterisation of joint-space legs (KR 16-2)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase
from api_schemas.motion import DwellModel, TimingOptionsModel

__all__ = ["REQUEST", "RESULT", "TimingJobRequest", "TimingResultModel"]


class TimingJobRequest(JobRequestBase):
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

    kind: Literal["timing"] = "timing"
    duration_s: float = Field(description="Total duration, s.")
    motion_time_s: float = Field(description="Time moving, s.")
    dwell_time_s: float = Field(description="Time standing still, s.")
    n_segments: int = Field(description="Trajectory segments (motion and dwell).")
    n_samples: int = Field(description="Rows of trajectory.csv.")
    max_abs_velocity_rad_s: list[float] = Field(description="Peak |qd| per joint, rad/s.")


REQUEST, RESULT = TimingJobRequest, TimingResultModel
