"""Measure a job kind's stage durations on a real run: the table behind its progress bar.

Runs one job through the service's own code path (the app's store, an in-process worker),
records every progress report the kind makes (stage, the stage's own fraction, wall time
since the attempt started) and prints the ``StageTable`` entries for
``service/jobs/stage_tables.py``: each stage's seconds from the end of the previous stage
to its last report, and up to 6 knots (own fraction -> fraction of the stage's time) for a
stage whose own fraction does not advance evenly.

    python -m bench.measure_stages '{"kind": "inspection", "part": {"demo": "bicycle-frame"}}' [runs]

With ``runs`` > 1 the job runs that many times in one process, the first is dropped (it
also pays the imports and JIT-cache loads a long-lived worker's jobs do not) and each
stage's seconds are the median over the others, the knots those of the run of median total:
one run on a shared machine is one draw of its load, and a table off by a stage's noise puts
the ETA off by as much.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from service.jobs import context
from service.jobs.worker import Worker
from service.settings import Settings
from service.store import open_store

Report = tuple[float, str, float]
Entry = tuple[str, float, list[tuple[float, float]]]  # a StageEntry's name, seconds, knots


def record(body: dict[str, Any], job_id: str = "bench") -> tuple[list[Report], float]:
    """The kind's reports ``(s since start, stage, own fraction)`` and the run's seconds."""
    reports: list[Report] = []
    original = context.JobContext.progress

    def spy(self: context.JobContext, stage: str, fraction: float, message: str = "") -> None:
        start = self.tracker.started_at if self.tracker is not None else time.time()
        reports.append((time.time() - start, stage, float(fraction)))
        original(self, stage, fraction, message)

    data = Path(tempfile.mkdtemp(prefix="thermoplan-stages-"))
    settings = Settings(data_dir=data, allow_anonymous=True, lease_s=10.0)
    store = open_store(settings.resolved_database_url())
    store.migrate()
    store.create_job(job_id, body["kind"], body, None)
    context.JobContext.progress = spy  # type: ignore[method-assign]
    try:
        t0 = time.time()
        assert Worker(store, settings, "bench").run_once()
        total = time.time() - t0
    finally:
        context.JobContext.progress = original  # type: ignore[method-assign]
    rec = store.get_job(job_id)
    assert rec is not None and rec.state == "succeeded", rec and rec.error
    store.close()
    return reports, total


def entries(reports: list[Report]) -> list[Entry]:
    """Runs of reports of one stage (a lower fraction starts a new run) as table entries."""
    runs: list[list[Report]] = []
    for r in reports:
        if runs and runs[-1][-1][1] == r[1] and r[2] >= runs[-1][-1][2]:
            runs[-1].append(r)
        else:
            runs.append([r])
    out, end = [], 0.0
    for run in runs:
        stop = run[-1][0]
        span = max(stop - end, 1e-3)
        knots = [(f, (t - end) / span) for t, _, f in run if 0.0 < f < 1.0 or len(run) > 2]
        step = max(1, len(knots) // 6)
        knots = [k for k in knots[::step] if k[0] < 1.0][:6]
        if len(run) <= 2:
            knots = []
        out.append((run[0][1], round(span, 3), [(round(a, 4), round(b, 4)) for a, b in knots]))
        end = stop
    return out


def median_entries(runs: list[list[Entry]]) -> list[Entry]:
    """Each stage's median seconds over ``runs`` (the same stages in the same order), with
    the knots of the run whose total is the median."""
    names = [[e[0] for e in run] for run in runs]
    assert all(n == names[0] for n in names), f"the runs report different stages: {names}"
    by_total = sorted(runs, key=lambda run: sum(e[1] for e in run))
    knots = by_total[len(by_total) // 2]
    return [
        (name, round(statistics.median(run[i][1] for run in runs), 3), knots[i][2])
        for i, name in enumerate(names[0])
    ]


def main() -> None:
    body = json.loads(sys.argv[1])
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    runs, totals, loads = [], [], []
    for i in range(n):
        reports, total = record(body, f"bench{i}")
        runs.append(entries(reports))
        totals.append(total)
        loads.append(os.getloadavg()[0])
    warm = slice(1, None) if n > 1 else slice(None)
    print(
        f"# {body}: {len(runs[warm])} of {n} runs, "
        f"{', '.join(f'{t:.1f}' for t in totals[warm])} s, "
        f"load {min(loads[warm]):.1f}-{max(loads[warm]):.1f} on {os.cpu_count()} cores"
    )
    for name, seconds, knots in median_entries(runs[warm]):
        k = ", ".join(f"({a}, {b})" for a, b in knots)
        print(f'    StageEntry("{name}", {seconds}' + (f", ({k},)" if knots else "") + "),")


if __name__ == "__main__":
    main()
