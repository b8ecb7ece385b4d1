"""Job progress from measured stage weights (service.jobs.progress) and its ETA.

The tracker is checked against a simulated run whose every stage takes its measured time
times one speed factor, seen through a writer that shows a report only at its next tick
(then the fraction is the elapsed share and the ETA the true rest, exactly), and a real
inspection job through the API is polled: its fraction never drops, and from 20 % on its
ETA is within a factor of 2 of the time the job really took to end, whatever the load.
"""

from __future__ import annotations

import os
import statistics
import threading
import time
from typing import Any

import pytest

from service.jobs.context import RUNNING_MAX_FRACTION, JobContext
from service.jobs.progress import (
    LAG_FIELD,
    StageEntry,
    StageTable,
    StageTracker,
    eta_seconds,
)
from service.jobs.registry import job_kinds
from service.jobs.stage_tables import TABLES
from service.jobs.worker import Worker

TABLE = StageTable(
    "test",
    "made up for the test",
    (
        StageEntry("load", 4.0),
        StageEntry("scan", 10.0, ((0.5, 0.25),)),  # the first half of the scan is quick
        StageEntry("think", 6.0),  # reports only its end
        StageEntry("scan", 2.0),  # a second round of the scan
        StageEntry("write", 8.0),
    ),
)


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


# (stage, own fraction, measured seconds into the run at which it is reported): every
# report comes no later than the end of the piece running at the one before it
SCRIPT = [("load", 0.0, 0.0), ("load", 1.0, 4.0), ("scan", 0.0, 4.0), ("scan", 0.5, 6.5),
          ("scan", 1.0, 14.0), ("think", 1.0, 20.0), ("scan", 0.0, 20.0), ("scan", 1.0, 22.0),
          ("write", 0.5, 26.0), ("write", 1.0, 30.0)]  # fmt: skip


def _run(speed: float, period: float) -> list[tuple[float, float, float | None, float]]:
    """Each stage takes ``speed`` x its measured seconds and a writer takes the newest
    report every ``period`` s (0: at once), as the worker's heartbeat does; a reader polls
    every 0.1 s and at each report: (t, fraction, eta at t, truth)."""
    clock = Clock()
    tr = StageTracker(TABLE, started_at=clock.t, clock=clock)
    total = TABLE.total_s * speed
    reports = []
    for stage, own, at in SCRIPT:
        clock.t = 1000.0 + at * speed
        got = tr.update(stage, own)
        assert got is not None
        reports.append((at * speed, got))
    out = []
    for t in sorted({0.1 * i for i in range(int(total / 0.1) + 1)} | {r[0] for r in reports}):
        # the writer's last tick (ticks at 0.37 + k * period, off the reports' times)
        seen = t if period == 0 else 0.37 + period * ((t - 0.37) // period)
        shown = [r for r in reports if r[0] <= seen]
        if shown:
            fraction, fields = shown[-1][1]
            fields = {**fields, LAG_FIELD: period}
            out.append((t, fraction, eta_seconds(fields, 1000.0 + t), total - t))
    return out


@pytest.mark.parametrize(("speed", "period"), [(1.0, 0.0), (3.7, 0.0), (1.0, 0.5), (3.7, 3.0)])
def test_fraction_is_the_elapsed_share_and_the_eta_the_true_rest(
    speed: float, period: float
) -> None:
    """A run on time seen through a writer: the ETA is the true rest at every poll, though
    the report shown is up to ``period`` old (the whole rest counts down, not its piece)."""
    rows = _run(speed, period)
    for t, fraction, eta, truth in rows:
        assert eta is not None
        if t > 4.0 * speed + period:  # once anything is done, the run's speed is known
            assert eta == pytest.approx(truth, abs=1e-3), (t, fraction, eta, truth)
    if period == 0:  # the fraction at a report is the measured time done over the total
        reported = {round(t, 6): f for t, f, _, _ in rows}
        assert reported[round(6.5 * speed, 6)] == pytest.approx(6.5 / 30)
        assert reported[round(20.0 * speed, 6)] == pytest.approx(20 / 30)
        assert _run(speed, 0.0)[-1][1] == pytest.approx(1.0)
    assert [f for _, f, _, _ in rows] == sorted(f for _, f, _, _ in rows)


def test_a_silent_stage_that_overruns_keeps_an_eta_above_zero() -> None:
    clock = Clock()
    tr = StageTracker(TABLE, started_at=clock.t, clock=clock)
    clock.t += 14.0
    got = tr.update("scan", 1.0)  # load and the first scan at the measured speed
    assert got is not None
    _, fields = got
    # "think" (6 s) then the rest (10 s): counts down to 10 s after 6 s, then grows
    assert eta_seconds(fields, clock.t) == pytest.approx(16.0)
    assert eta_seconds(fields, clock.t + 6.0) == pytest.approx(10.0)
    assert eta_seconds(fields, clock.t + 9.0) == pytest.approx(13.0)
    # seen through a writer of period 0.5 s: the countdown goes on until a newer report
    # would have been written, then grows on from there (no jump)
    lagged = {**fields, LAG_FIELD: 0.5}
    assert eta_seconds(lagged, clock.t + 6.5) == pytest.approx(9.5)
    assert eta_seconds(lagged, clock.t + 6.5 + 1e-6) == pytest.approx(9.5, abs=1e-5)
    assert eta_seconds(lagged, clock.t + 9.0) == pytest.approx(12.0)


def test_stages_the_table_lacks_and_restarts_keep_the_fraction() -> None:
    clock = Clock()
    tr = StageTracker(TABLE, started_at=clock.t, clock=clock)
    assert tr.update("load", 1.0) is not None
    assert tr.update("unknown", 0.5) is None
    first = tr.update("scan", 0.5)
    again = tr.update("scan", 0.0)  # a scan restarting is its second round
    assert first is not None and again is not None and again[0] > first[0]
    assert again[0] == pytest.approx(20 / 30)


def test_knots_map_the_own_fraction_to_the_time_fraction() -> None:
    e = StageEntry("scan", 10.0, ((0.5, 0.25),))
    assert [e.time_fraction(x) for x in (0.0, 0.25, 0.5, 0.75, 1.0, 2.0)] == pytest.approx(
        [0.0, 0.125, 0.25, 0.625, 1.0, 1.0]
    )
    assert StageEntry("x", 1.0).time_fraction(0.3) == pytest.approx(0.3)


def test_the_packaged_tables_are_well_formed() -> None:
    assert TABLES, "no measured table"
    for table in TABLES:
        assert table.kind in job_kinds() and "bench.measure_stages" in table.measured
        assert table.total_s > 0 and all(e.seconds >= 0 for e in table.entries)
        for e in table.entries:
            xs = [0.0, *(k[0] for k in e.knots), 1.0]
            ys = [0.0, *(k[1] for k in e.knots), 1.0]
            assert xs == sorted(xs) and ys == sorted(ys), (table.kind, e)


def test_context_with_a_table_weighs_and_stays_monotone(app: Any, settings: Any) -> None:
    ctx = JobContext("j", 1, "w", app.state.store, settings)
    ctx.use_stages(TABLE)
    ctx.progress("load", 1.0)
    assert ctx.reached_fraction == pytest.approx(4 / 30)
    ctx.progress("unknown", 0.9)  # not in the table: where it was
    assert ctx.reached_fraction == pytest.approx(4 / 30)
    ctx.progress("write", 1.0)
    assert ctx.reached_fraction == RUNNING_MAX_FRACTION
    p = ctx.take_progress()
    assert p is not None and {"reported_at", "piece_s", "rest_s", LAG_FIELD} <= set(p)


def test_context_measures_the_writers_cadence(app: Any, settings: Any) -> None:
    """The stored progress carries the longest gap between the writer's takes: a newer
    report waits up to that long to be seen (eta_seconds allows for it)."""
    ctx = JobContext("j", 1, "w", app.state.store, settings)
    ctx.use_stages(TABLE)
    ctx.take_progress()  # nothing reported yet: None, but the cadence is measured
    time.sleep(0.15)
    assert ctx.take_progress() is None
    ctx.progress("load", 1.0)
    time.sleep(0.05)
    first = ctx.take_progress()
    assert first is not None and 0.15 <= first[LAG_FIELD] < 5.0
    ctx.progress("scan", 0.5)
    second = ctx.take_progress()  # a quick take does not shrink the longest gap
    assert second is not None and second[LAG_FIELD] == first[LAG_FIELD]
    # a kind without a table has no ETA fields and gets no cadence either
    plain = JobContext("k", 1, "w", app.state.store, settings)
    plain.progress("x", 0.5)
    got = plain.take_progress()
    assert got is not None and LAG_FIELD not in got


QUICK_INSPECTION = {
    "kind": "inspection",
    "part": {"demo": "plate"},
    "options": {
        "coverage": {
            "candidates": {"n_samples": 40, "tilts_rad": [0.0], "rolls_rad": [0.0]},
            "max_viewpoints": 4,
            "improve": False,
        },
        "motion": {"sequencing_time_limit_s": 1.0, "refine_viewpoints": False},
    },
}
_POLL_S = 0.05


def _write_period(settings: Any) -> float:
    """How often the worker's heartbeat writes progress (service.jobs.worker): a reader sees
    the job as it was up to this long ago, whatever the ETA's model."""
    return float(min(settings.lease_s / 3.0, 0.5))


@pytest.mark.slow
def test_a_real_inspection_job_progresses_evenly(client: Any, app: Any, settings: Any) -> None:
    # A warm worker, as the table was measured: a process's first job also pays imports and
    # JIT-cache loads (seconds, whatever the load) that a long-lived worker's jobs do not.
    assert client.post("/v1/jobs", json=QUICK_INSPECTION).status_code == 202
    assert Worker(app.state.store, settings, "w").run_once()
    r = client.post("/v1/jobs", json=QUICK_INSPECTION)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    worker = threading.Thread(target=Worker(app.state.store, settings, "w").run_once)
    worker.start()
    polls, loads, deadline = [], [], time.monotonic() + 600
    while True:
        job = client.get(f"/v1/jobs/{jid}").json()
        polls.append((time.time(), job))
        loads.append(os.getloadavg()[0])
        if job["done"]:
            break
        # a worker gone since that read must have finished the job: the next read says so
        assert worker.is_alive() or client.get(f"/v1/jobs/{jid}").json()["done"], job
        assert time.monotonic() < deadline, job
        time.sleep(_POLL_S)
    worker.join()
    assert job["state"] == "succeeded", job["error"]
    end = job["finished_at"]
    running = [(t, j) for t, j in polls if j["state"] == "running"]
    fractions = [j["progress"]["fraction"] for _, j in running]
    assert fractions == sorted(fractions), fractions
    late = [(t, j) for t, j in running if j["progress"]["fraction"] >= 0.2]
    # ~3 s on a quiet machine, 60 % of it before 20 % (the cell is silent): polled every
    # 50 ms, still >= 5 polls
    assert len(late) >= 5, f"only {len(late)} polls after 20 %: {fractions}"
    load = statistics.median(loads)
    # Judged with one write period added to both sides: what the store cannot have seen yet
    # (the poll adds nothing: eta_s is computed as the request is served, the truth from
    # when its answer arrived, milliseconds later).
    lag = _write_period(settings)
    ratios = []
    for t, j in late:
        truth, eta = end - t, j["eta_s"]
        assert eta is not None
        ratio = (eta + lag) / (truth + lag)
        assert 0.5 <= ratio <= 2.0, (f"ETA/truth {ratio:.2f} outside 2x at load {load:.1f}",
                                     round(t - job["started_at"], 2), j["progress"], eta,
                                     round(truth, 2))  # fmt: skip
        ratios.append(ratio)
    print(f"{len(late)} polls after 20 % of {end - job['started_at']:.1f} s at load {load:.1f}: "
          f"ETA / truth {min(ratios):.2f} .. {max(ratios):.2f}")  # fmt: skip
