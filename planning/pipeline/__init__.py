"""The planning stages chained: ``plan_inspection(part, options=InspectionOptionsModel())``.

part -> cell -> coverage (``planning.coverage``) -> sequencing (``planning.sequencing``, handed
to motion as its sequencer) -> transitions and timing (``planning.motion``, ``planning.timing``).
"""

from planning.pipeline.inspection import (
    InspectionPlan,
    Refinement,
    plan_inspection,
    stage_progress,
)

__all__ = ["InspectionPlan", "Refinement", "plan_inspection", "stage_progress"]
