"""Acceptance criteria of an inspection and the verdict a result states against them.

A criterion is a limit on one figure of the mapped result, over the whole part or over one
labelled region of it (``part.label_names``: the tubes of the demo frame). Wall and defect
limits *reject* a part; coverage and unresolved share make it *need review* (the inspection
could not see or resolve enough to decide). SI units; the unit is in each field's name.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen

__all__ = [
    "AcceptanceCriteriaModel",
    "CriterionOutcomeModel",
    "FailedRegionModel",
    "LimitsModel",
    "VerdictModel",
]

Verdict = Literal["accepted", "rejected", "needs_review"]
Outcome = Literal["pass", "fail", "uncertain", "not_measured"]


class LimitsModel(Frozen):
    """Limits over one scope (the whole part or a region); null switches a limit off."""

    min_wall_m: float | None = Field(
        default=None, gt=0, description="Smallest wall allowed, m (absolute)."
    )
    max_wall_m: float | None = Field(
        default=None, gt=0, description="Largest wall allowed, m (absolute)."
    )
    # 0.75 is the defect-call fraction of the twin inspection (service.virtual.twin.inspect): a wall
    # below it is a defect; 0.85 / 1.15 leave the thickness methods' few per cent of error
    # plus the lay-up tolerance of a hand-laid tube.
    min_wall_fraction: float | None = Field(
        default=0.85,
        gt=0,
        description="Smallest wall allowed as a fraction of the CAD's nominal wall (default "
        "0.85), outside the faces called defects (the defect limits judge those).",
    )
    max_wall_fraction: float | None = Field(
        default=1.15, gt=0, description="Largest wall allowed as a fraction of nominal (1.15)."
    )
    wall_tail_share: float = Field(
        default=0.02,
        ge=0,
        lt=0.5,
        description="Share of the measured area left out at each end of the wall distribution "
        "before the wall limits apply (mapping outliers at tube rims; default 0.02; 0 = the "
        "extreme face values).",
    )
    # 25 mm^2: a 5.6 mm disc, about two faces of the demo mesh; one called face (12 mm^2) is
    # within it, since a single face is the support of one fit's noise.
    max_defect_area_m2: float | None = Field(
        default=2.5e-5,
        ge=0,
        description="Largest area of one defect region allowed, m^2 (default 2.5e-5 = 25 mm^2, "
        "a 5.6 mm disc; 0: no defect tolerated).",
    )
    max_defect_wall_loss_m: float | None = Field(
        default=None,
        ge=0,
        description="Largest depth of a defect allowed, as the wall it cuts off the load path: "
        "nominal wall minus the depth of the defect layer (median over the region), m. Off "
        "by default.",
    )
    min_coverage: float | None = Field(
        default=0.5,
        ge=0,
        le=1,
        description="Smallest share of the scope's area the inspection must see (default 0.5); "
        "below it the verdict is needs_review.",
    )
    max_unresolved_share: float | None = Field(
        default=0.2,
        ge=0,
        le=1,
        description="Largest share of the seen area whose wall may stay unresolved (default "
        "0.2); above it the verdict is needs_review.",
    )


class AcceptanceCriteriaModel(Frozen):
    """Whole-part limits and, optionally, other limits for named regions."""

    part: LimitsModel = Field(
        default_factory=LimitsModel, description="Limits over the whole part (defaults stated)."
    )
    # 20 mm: the calls of a delamination gather on its rim (the edge has the largest lateral
    # contrast); on the quick demo the calls of the 12 mm-radius defect lie 9-12 mm from its
    # centre, so a link of 20 mm joins a rim up to ~20 mm across into one region.
    defect_link_m: float = Field(
        default=0.02,
        gt=0,
        description="Called defect faces whose centres are this close (m) belong to one defect "
        "region (single linkage), whose area and depth the defect limits judge (default 20 mm).",
    )
    wall_scatter_radius_m: float = Field(
        default=0.01,
        gt=0,
        le=0.1,
        description="A face's wall uncertainty is the scatter (1.4826 MAD) of the measured "
        "walls of its region's faces within this distance, m (default 10 mm): a wall limit "
        "fails only where the wall is beyond it by more than 3 of those sigmas, else it is "
        "uncertain (needs_review).",
    )
    regions: dict[str, LimitsModel] = Field(
        default_factory=dict,
        description="Region name (a part label, e.g. 'down_tube') -> its own limits, judged "
        "over that region in addition to the whole-part limits.",
    )


class CriterionOutcomeModel(Frozen):
    """One limit judged on one scope."""

    criterion: str = Field(description="The limit's field name in `LimitsModel`.")
    scope: str = Field(description="'part' or the region's name.")
    measured: float | None = Field(description="The measured figure (SI; null: not measured).")
    limit: float = Field(description="The limit (SI).")
    outcome: Outcome = Field(
        description="pass; fail; uncertain (a wall limit the measured tail breaks, but within "
        "the measured scatter: needs_review, not rejected); not_measured."
    )
    uncertainty: float | None = Field(
        default=None,
        description="Wall limits: the scope's 1-sigma scatter of the figure (area-weighted "
        "median over its measured faces of each face's neighbourhood scatter, SI); null "
        "elsewhere or where too few neighbours were measured.",
    )
    effect: Literal["reject", "review"] = Field(
        description="What a failure makes the verdict: rejected or needs_review."
    )


class FailedRegionModel(Frozen):
    """Where a failed criterion is on the mesh."""

    criterion: str
    scope: str = Field(description="'part' or the region's name the criterion was judged on.")
    region: str = Field(description="The part label most of the failing faces belong to.")
    area_m2: float = Field(ge=0, description="Area of the failing faces, m^2.")
    centroid_m: tuple[float, float, float] = Field(
        description="Area-weighted centre of the failing faces, part frame, m."
    )
    face_ids: list[int] = Field(description="The failing faces (mesh face indices), ascending.")
    measured: float | None = Field(default=None, description="The region's figure (SI).")


class VerdictModel(Frozen):
    """The decision on the part: accepted, rejected or needs_review, and why."""

    verdict: Verdict = Field(
        description="rejected if a reject limit fails; else needs_review if a review limit "
        "fails, a wall limit is uncertain or a limit could not be measured; else accepted."
    )
    criteria: list[CriterionOutcomeModel]
    failed_regions: list[FailedRegionModel] = Field(
        description="The faces behind each failed criterion, by region."
    )
    acceptance: AcceptanceCriteriaModel = Field(description="The criteria judged (as given).")
