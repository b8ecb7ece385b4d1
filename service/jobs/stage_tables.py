"""Measured stage durations of the kinds whose progress is weighed (service.jobs.progress).

Each table is printed by ``python -m bench.measure_stages '<request>'`` (one job through
the worker's own code path; each stage's seconds from the end of the previous stage to its
last report, knots where its own fraction does not advance evenly in time). The entries
follow the order the inspection kind reports them: the cell, the candidates and their
reachability, the refill round (its ``candidates`` report ends the first round's
visibility), the visibility of both, the greedy selection, the set cover, the motion, then
the artifacts (whose first report also waits for the nearest-neighbour motion plan the
pipeline compares with, which reports nothing).

The shares depend on the options (set cover is 30-36 % of a default run and absent without
``improve``) and on the machine's load (the MILP and the sequencing stop at a wall-time
limit, the rest slows with the load), so the ETA holds within a factor of 2 on runs like
the measured ones; a request far from both (another part, other sample counts) is weighed
by the nearer table all the same and its ETA may be off by more.
"""

from __future__ import annotations

from api_schemas.kinds.inspection import InspectionJobRequest
from service.jobs.progress import StageEntry, StageTable

__all__ = ["INSPECTION_DEFAULT", "INSPECTION_QUICK", "TABLES", "inspection_stages"]

# The demo frame with the default options, three runs on 2 cores shared with other
# sessions (2026-12-21: 201 s at load ~15, 471 s at load ~23, 216 s at load ~20): each
# stage the median of the three, the knots of the 216 s run.
INSPECTION_DEFAULT = StageTable(
    "inspection",
    "python -m bench.measure_stages '{\"kind\": \"inspection\", \"part\": {\"demo\": "
    "\"bicycle-frame\"}}', 3 runs at load 15-23 on 2 cores (201, 471, 216 s), median",
    (
        StageEntry("cell", 19.49),
        StageEntry("coverage/candidates", 0.25),
        StageEntry("coverage/reachability", 24.4, ((0.0, 0.003), (0.1555, 0.2812),
                   (0.3109, 0.3738), (0.4664, 0.4801), (0.6219, 0.6634), (0.7774, 0.7943))),
        StageEntry("coverage/candidates", 14.69),
        StageEntry("coverage/reachability", 7.93, ((0.0, 0.0052), (0.1628, 0.2972),
                   (0.3255, 0.6158), (0.4883, 0.7612), (0.6511, 0.8723), (0.8138, 0.9394))),
        StageEntry("coverage/visibility", 0.98),
        StageEntry("coverage/greedy", 4.76),
        StageEntry("coverage/setcover", 79.0),
        StageEntry("motion/motion", 16.45, ((0.0, 0.0783), (0.175, 0.4405), (0.325, 0.4771),
                   (0.475, 0.6313), (0.625, 0.6531), (0.775, 0.7315))),
        StageEntry("artifacts", 35.22, ((0.0, 0.6929), (0.1667, 0.6997), (0.3333, 0.9232),
                   (0.5, 0.9233), (0.6667, 0.9233), (0.8333, 0.9248))),
    ),
)  # fmt: skip

# The quick plate of the service tests (40 samples, one tilt and roll, <= 4 views, no set
# cover, 1 s sequencing) on a warm worker: 2026-12-21 22:35, 11 runs in one process, the
# first dropped (a fresh process's first job also pays its imports and JIT-cache loads),
# each stage the median of the other 10 (6.0-6.7 s), load 10.9-11.5 on 2 cores. The shares
# are those of 59 warm runs polled through the API at load 3-13 within 0.02 (cell 0.60-0.62,
# reachability 0.23, artifacts 0.05-0.06); the earlier table, one run at load 22, gave the
# artifacts 0.11 and so put the ETA of a quick job's last second off by up to 3x.
INSPECTION_QUICK = StageTable(
    "inspection",
    "python -m bench.measure_stages with tests/service/test_service_progress.py's "
    "QUICK_INSPECTION and runs=11 (10 warm, median), load 11 on 2 cores (6.0-6.7 s)",
    (
        StageEntry("cell", 3.628),
        StageEntry("coverage/candidates", 0.034),
        StageEntry("coverage/reachability", 0.009),
        StageEntry("coverage/candidates", 0.138),
        StageEntry("coverage/reachability", 1.413, ((0.0, 0.0037), (0.1647, 0.1905),
                   (0.3294, 0.3491), (0.4941, 0.5085), (0.6588, 0.6807), (0.8235, 0.8542))),
        StageEntry("coverage/visibility", 0.155),
        StageEntry("coverage/greedy", 0.037),
        StageEntry("coverage/setcover", 0.001),
        StageEntry("motion/motion", 0.32, ((0.0, 0.0677), (0.05, 0.9985), (0.2625, 0.9989),
                   (0.475, 0.9991), (0.6875, 0.9994), (0.92, 0.9995))),
        StageEntry("artifacts", 0.347, ((0.0, 0.0369), (0.1667, 0.0559), (0.3333, 0.6876),
                   (0.5, 0.6885), (0.6667, 0.6891), (0.8333, 0.6973))),
    ),
)  # fmt: skip

TABLES = (INSPECTION_DEFAULT, INSPECTION_QUICK)


def inspection_stages(request: InspectionJobRequest) -> StageTable:
    """The table measured nearer ``request``: with the set cover (``improve``, the default)
    or without (a quick plan)."""
    return INSPECTION_DEFAULT if request.options.coverage.improve else INSPECTION_QUICK
