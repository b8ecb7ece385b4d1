"""Part placement search: poses on the fixture (offset, yaw, flip), each planned cheaply.

Options: ``api_schemas.coverage.PlacementOptionsModel``.
"""

from planning.placement.placement import (
    Placement,
    PlacementResult,
    candidate_part_poses,
    place_part,
    placement_score,
    travel_estimate_s,
)

__all__ = [
    "Placement",
    "PlacementResult",
    "candidate_part_poses",
    "place_part",
    "placement_score",
    "travel_estimate_s",
]
