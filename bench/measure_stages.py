"""Measure a job kind's stage durations on a real run: the table behind its progress bar.

Runs one job through the service's own code path (the app's store, an in-process worker),
records every progress report the kind makes (stage, the stage's own fraction, wall time
since the attempt started) and prints the ``StageTable`` entries for
``service/jobs/stage_tables.py``: each stage's seconds from the end of the previous stage
to its last report, and up to 6 knots (own fraction -> fraction of the stage's time) for a
stage whose own fraction does not advance evenly.

    python -m bench.measure_stages '{"kind": "inspection", "part": {"demo": "bicycle-frame"}}' [runs]

With ``runs`` > 1 the job runs that many times in one process and the last run is printed:
a long-lived worker's steady state (imports done, the robot model and demo parts cached).
"""

from __future__ import annotations

import json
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


def entries(reports: list[Report]) -> list[tuple[str, float, list[tuple[float, float]]]]:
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


def main() -> None:
    body = json.loads(sys.argv[1])
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    for i in range(runs):
        reports, total = record(body, f"bench{i}")
    print(f"# {body}: {total:.1f} s, {len(reports)} reports")
    for name, seconds, knots in entries(reports):
        k = ", ".join(f"({a}, {b})" for a, b in knots)
        print(f'    StageEntry("{name}", {seconds}' + (f", ({k},)" if knots else "") + "),")


if __name__ == "__main__":
    main()
