"""Part models: the summary of a loaded part and the metadata of a part upload."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.common import Frozen
from api_schemas.rules import all_of, exactly_one_of, relation_error

__all__ = [
    "BoxSelectorModel",
    "DemoPartName",
    "DemoPartRef",
    "FileType",
    "NominalRegionModel",
    "NominalRegionsModel",
    "PartInfo",
    "PartRef",
    "PlaneSelectorModel",
    "StoredPartRef",
]

Units = Literal["m", "cm", "mm", "in"]
# Meshes (coordinates in the declared units) and CAD B-reps (STEP/IGES: the file declares its
# unit; meshed by OpenCASCADE to a chordal tolerance).
FileType = Literal["stl", "obj", "ply", "glb", "step", "stp", "iges", "igs"]
# The contract's list of built-in parts; planning.parts.DEMO_PARTS maps each name to its maker
# (a test keeps the two equal).
DemoPartName = Literal["bicycle-frame", "plate", "tube"]


class PartInfo(Frozen):
    """Summary of a validated part (all lengths in metres, after unit conversion)."""

    name: str = Field(description="Part name.")
    units: Units = Field(description="Units of the original file ('m', 'cm', 'mm' or 'in').")
    n_faces: int = Field(ge=0, description="Number of triangles.")
    n_vertices: int = Field(ge=0, description="Number of vertices.")
    area_m2: float = Field(ge=0, description="Total surface area in m^2.")
    bounds_m: tuple[tuple[float, float, float], tuple[float, float, float]] = Field(
        description="Axis-aligned bounds [min xyz, max xyz] in metres, part frame."
    )
    watertight: bool = Field(description="True if every edge is shared by exactly two faces.")
    labels: list[str] = Field(description="Names of the face regions (e.g. tube names).")
    warnings: list[str] = Field(
        default_factory=list, description="Non-fatal validation findings (not watertight, ...)."
    )
    sha256: str | None = Field(
        default=None, description="SHA-256 (hex) of the uploaded file bytes; null for demo parts."
    )


class DemoPartRef(Frozen):
    """One of the built-in demo parts."""

    demo: DemoPartName = Field(
        description="Built-in procedural part: bicycle-frame (CFRP frame), plate (0.3 x 0.2 m), tube."
    )


class StoredPartRef(Frozen):
    """A part uploaded with ``POST /v1/parts``."""

    part_id: str = Field(
        pattern=r"^[0-9a-f]{64}$", description="sha256 (hex) of the uploaded mesh file."
    )


PartRef = DemoPartRef | StoredPartRef


class BoxSelectorModel(Frozen):
    """The faces whose centroid lies inside an axis-aligned box of the part frame."""

    min_m: tuple[float, float, float] = Field(description="Lower corner, m, part frame.")
    max_m: tuple[float, float, float] = Field(description="Upper corner, m, part frame.")

    @model_validator(mode="after")
    def _ordered(self) -> BoxSelectorModel:
        if any(lo > hi for lo, hi in zip(self.min_m, self.max_m, strict=True)):
            raise relation_error(
                "unordered", f"box: min_m {self.min_m} must not exceed max_m {self.max_m}"
            )
        return self


class PlaneSelectorModel(Frozen):
    """The faces whose centroid lies on the side of a plane its normal points to."""

    point_m: tuple[float, float, float] = Field(description="A point of the plane, m.")
    # Not (0, 0, 0): JSON Schema compares numbers by value, so 0, 0.0 and -0.0 are all zero.
    normal: tuple[float, float, float] = Field(
        description="Normal (any length > 0).",
        json_schema_extra={"not": {"items": {"const": 0}}},
    )

    @model_validator(mode="after")
    def _nonzero(self) -> PlaneSelectorModel:
        if not any(self.normal):
            raise ValueError("plane: normal must not be the zero vector")
        return self


class NominalRegionModel(Frozen):
    """One region of the part and its nominal wall; exactly one selector."""

    model_config = ConfigDict(json_schema_extra=all_of(exactly_one_of("label", "box", "plane")))

    name: str = Field(min_length=1, max_length=100, description="Region name (a face label).")
    thickness_m: float = Field(gt=0.0, le=0.1, description="Nominal wall, m.")
    label: str | None = Field(
        default=None, description="The faces already carrying this label (e.g. a body name)."
    )
    box: BoxSelectorModel | None = Field(default=None, description="Box selector.")
    plane: PlaneSelectorModel | None = Field(default=None, description="Half-space selector.")

    @model_validator(mode="after")
    def _one_selector(self) -> NominalRegionModel:
        given = [k for k in ("label", "box", "plane") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                f"region {self.name!r}: give exactly one of label, box, plane (got {given})"
            )
        return self


class NominalRegionsModel(Frozen):
    """Per-region nominal wall of a part: later regions override earlier ones on the faces
    they both select; faces no region selects keep ``default_thickness_m``."""

    default_thickness_m: float | None = Field(
        default=None,
        gt=0.0,
        le=0.1,
        description="Wall of the faces no region selects, m (null: the part's own).",
    )
    regions: list[NominalRegionModel] = Field(min_length=1, description="The regions, in order.")
