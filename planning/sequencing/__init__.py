"""Sequencing: the order in which the robot visits the viewpoints.

* :func:`solve_tsp` — symmetric TSP (Held–Karp for n <= 12, else a compiled iterated
  2-opt/Or-opt local search; ``TspOptions(engine="auto")`` runs small n in plain Python,
  without numba), on a distance matrix or coordinates.
* :func:`read_tsplib`, :func:`tsplib_distance_matrix` — TSPLIB95 input with its exact rounding.
* :func:`sequence_viewpoints` — generalised TSP in joint space: one IK branch per viewpoint and
  an order, from home and back, minimising :func:`joint_travel_time` (or known leg times,
  such as the motion stage's planned detours, where given).
* :func:`refine_viewpoints` — local optimisation of the viewpoints inside their tolerances
  (standoff, tilt, roll) that keeps coverage through an injected check.

Errors are :class:`planning.errors.SequencingError`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from api_schemas.lazy import lazy_getattr

if TYPE_CHECKING:
    from planning.sequencing.gtsp import (
        HOME_STOP,
        LegTimes,
        SequenceResult,
        SequencingOptions,
        branch_dp,
        greedy_sequence,
        sequence_viewpoints,
    )
    from planning.sequencing.refine import (
        RefineOptions,
        RefineResult,
        refine_viewpoints,
        tolerance_pose,
    )
    from planning.sequencing.travel_time import LimitsLike, joint_travel_time, travel_time_matrix
    from planning.sequencing.tsp import TourResult, TspOptions, held_karp, solve_tsp, tour_length
    from planning.sequencing.tsplib import (
        TsplibInstance,
        read_optimum,
        read_solutions,
        read_tsplib,
        tsplib_distance,
        tsplib_distance_matrix,
    )

# Each name's module, loaded on first use: reading a TSPLIB file needs neither numba (the
# kernels, ~1 s to import) nor the robot models behind refine.
_MODULE = {
    **dict.fromkeys(
        ("HOME_STOP", "LegTimes", "SequenceResult", "SequencingOptions", "branch_dp", "greedy_sequence",
         "sequence_viewpoints"), "gtsp"),
    **dict.fromkeys(("RefineOptions", "RefineResult", "refine_viewpoints", "tolerance_pose"),
                    "refine"),
    **dict.fromkeys(("LimitsLike", "joint_travel_time", "travel_time_matrix"), "travel_time"),
    **dict.fromkeys(("TourResult", "TspOptions", "held_karp", "solve_tsp", "tour_length"), "tsp"),
    **dict.fromkeys(("TsplibInstance", "read_optimum", "read_solutions", "read_tsplib",
                     "tsplib_distance", "tsplib_distance_matrix"), "tsplib"),
}  # fmt: skip


__getattr__ = lazy_getattr(__name__, _MODULE)


__all__ = [
    "HOME_STOP",
    "LegTimes",
    "LimitsLike",
    "RefineOptions",
    "RefineResult",
    "SequenceResult",
    "SequencingOptions",
    "TourResult",
    "TspOptions",
    "TsplibInstance",
    "branch_dp",
    "greedy_sequence",
    "held_karp",
    "joint_travel_time",
    "read_optimum",
    "read_solutions",
    "read_tsplib",
    "refine_viewpoints",
    "sequence_viewpoints",
    "solve_tsp",
    "tolerance_pose",
    "tour_length",
    "travel_time_matrix",
    "tsplib_distance",
    "tsplib_distance_matrix",
]


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
