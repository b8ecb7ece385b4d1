"""``part_check``: load a part (demo or uploaded) and summarise its geometry."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase
from api_schemas.parts import PartRef

__all__ = [
    "REQUEST",
    "RESULT",
    "PartCheckJobRequest",
    "PartCheckOptionsModel",
    "PartCheckResultModel",
]


class PartCheckOptionsModel(Frozen):
    """Options of the part-check job."""

    sample_points: int = Field(
        default=0,
        ge=0,
        le=100_000,
        description="Surface points to sample (seeded) into the points.csv artifact; 0 = none.",
    )
    seed: int = Field(default=0, ge=0, description="Seed of the surface sampling.")


class PartCheckJobRequest(JobRequestBase):
    """`kind = part_check`: load a part and summarise its geometry (fast)."""

    kind: Literal["part_check"]
    part: PartRef
    options: PartCheckOptionsModel = Field(default_factory=PartCheckOptionsModel)


class PartCheckResultModel(Frozen):
    """Geometry summary of a part: SI units (m, m^2)."""

    kind: Literal["part_check"] = "part_check"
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


REQUEST, RESULT = PartCheckJobRequest, PartCheckResultModel
