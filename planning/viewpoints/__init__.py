"""Candidate viewpoints: seeded surface samples, dilated by the standoff, tilted and rolled,
filtered by line of sight, inverse kinematics (all branches) and cell collision checks."""

from planning.viewpoints.candidates import (
    CandidateSet,
    generate_candidates,
    view_directions,
)
from planning.viewpoints.reachability import DROP_REASONS, ReachabilityReport, filter_reachable
from planning.viewpoints.sampling import sample_surface

__all__ = [
    "DROP_REASONS",
    "CandidateSet",
    "ReachabilityReport",
    "filter_reachable",
    "generate_candidates",
    "sample_surface",
    "view_directions",
]
