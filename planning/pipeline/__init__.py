"""The planning stages chained: ``plan_inspection(part, options=InspectionOptionsModel())``.

part -> cell -> coverage (``planning.coverage``) -> sequencing (``planning.sequencing``, handed
to motion as its sequencer) -> transitions and timing (``planning.motion``, ``planning.timing``).
``plan_baseline(plan)``: the plain greedy + nearest-neighbour plan on the same candidates.
"""

from planning.pipeline.baseline import BaselinePlan, nearest_neighbour_sequencer, plan_baseline
from planning.pipeline.inspection import (
    InspectionPlan,
    Refinement,
    plan_inspection,
    stage_progress,
)

__all__ = [
    "BaselinePlan",
    "InspectionPlan",
    "Refinement",
    "nearest_neighbour_sequencer",
    "plan_baseline",
    "plan_inspection",
    "stage_progress",
]
