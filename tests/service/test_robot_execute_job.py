"""The ``execute`` job kind: plan -> execute on the simulator, progress, cancel, refusals."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np
import pytest

from api_schemas.kinds.execute import ExecuteJobRequest
from service.errors import JobCancelled, JobInputError
from service.jobs.context import JobContext
from service.jobs.kinds.execute import run_execute
from service.robot.execution import CaptureWindow, ExecutionEvent

FAST_COVERAGE = {
    "candidates": {"n_samples": 40, "tilts_rad": [0.0], "rolls_rad": [0.0]},
    "max_viewpoints": 3,
    "improve": False,
}
FAST_MOTION = {"sequencing_time_limit_s": 1.0, "refine_viewpoints": False}


def _run(client: Any, run_jobs: Any, body: dict[str, Any], state: str = "succeeded") -> Any:
    r = client.post("/v1/jobs", json=body)
    assert r.status_code == 202, r.text
    run_jobs()
    job = client.get(f"/v1/jobs/{r.json()['id']}").json()
    assert job["state"] == state, job["error"]
    return job


@pytest.fixture
def motion_job(client: Any, run_jobs: Any) -> dict[str, Any]:
    cov = _run(client, run_jobs, {"kind": "coverage", "part": {"demo": "plate"},
                                  "options": FAST_COVERAGE})  # fmt: skip
    return _run(client, run_jobs, {"kind": "motion", "coverage_job_id": cov["id"],
                                   "options": FAST_MOTION})  # fmt: skip


@pytest.mark.slow
def test_plan_then_execute_on_the_simulator(
    client: Any, run_jobs: Any, motion_job: dict[str, Any]
) -> None:
    job = _run(client, run_jobs, {"kind": "execute", "motion_job_id": motion_job["id"],
                                  "dwell_scale": 0.02})  # fmt: skip
    res = job["result"]
    plan = motion_job["result"]
    assert res["kind"] == "execute" and res["adapter"] == "sim" and res["completed"]
    assert res["cycle_ms"] == 12  # the service default (settings.rsi_cycle_ms)
    assert res["viewpoints_reached"] == plan["order"]
    assert res["max_viewpoint_error_deg"] < 0.01 and res["capped_steps"] == 0
    stops = [e["index"] for e in res["events"] if e["kind"] == "capture_stopped"]
    assert stops == plan["order"]
    # Re-timed in the plan's own cell, the via points blend as planned: every capture starts
    # when the stored segments (dwells scaled by 0.02) say, not later as a stop at every via
    # point would make it.
    scaled = [d * (0.02 if k == "dwell" else 1.0)
              for d, k in zip(plan["segment_durations_s"], plan["segment_kinds"], strict=True)]  # fmt: skip
    starts = np.concatenate([[0.0], np.cumsum(scaled)])
    dwell_starts = [starts[i] for i, k in enumerate(plan["segment_kinds"]) if k == "dwell"]
    settle = 0.02 * plan["dwell"]["settle_s"]
    got = [e["plan_time_s"] for e in res["events"] if e["kind"] == "capture_started"]
    np.testing.assert_allclose(got, np.add(dwell_starts[: len(got)], settle), atol=0.013)
    r = client.get(f"/v1/jobs/{job['id']}/artifacts/execution_log.csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert len(rows) == res["n_packets"]
    q = np.array([[float(row[f"q{i}_act_rad"]) for i in range(1, 7)] for row in rows])
    np.testing.assert_allclose(q[0], plan["home_rad"], atol=1e-7)
    np.testing.assert_allclose(q[-1], plan["home_rad"], atol=1e-7)
    # every visited viewpoint's joints were reached
    for vq in plan["viewpoint_q_rad"]:
        assert np.min(np.max(np.abs(q - vq), axis=1)) < np.radians(0.01)
    # the digital twin recorded a thermogram at every capture; one goes through analysis and
    # gives back the plate's 3 mm wall (plan -> execute -> analyse, no hardware)
    assert res["twin_viewpoints"] == plan["order"]
    assert len(res["twin_thermogram_ids"]) == len(plan["order"])
    near_counts = []
    for tid in res["twin_thermogram_ids"]:
        tg = client.get(f"/v1/thermograms/{tid}").json()
        assert tg["n_frames"] == 10 + 250 and abs(tg["frame_rate_hz"] - 10.0) < 1e-9
        ana = _run(client, run_jobs, {"kind": "analysis", "thermogram_id": tid,
                                      "options": {"cold_frames": 10}})  # fmt: skip
        wall = np.loadtxt(
            io.StringIO(client.get(f"/v1/jobs/{ana['id']}/artifacts/thickness_m.csv").text),
            delimiter=",",
        )
        # the plate's lit pixels read its wall; pixels without signal (the cell behind it,
        # the plate outside the lamp's footprint) are unresolved (NaN), never a wall
        near_counts.append(int((np.abs(wall[np.isfinite(wall)] - 3.0e-3) < 0.15e-3).sum()))
        assert np.isfinite(wall).sum() - near_counts[-1] < 0.02 * wall.size
    assert max(near_counts) > 100, near_counts  # the best-lit view sees the plate


@pytest.mark.slow
def test_capture_hook_and_cancel(app: Any, settings: Any, motion_job: dict[str, Any]) -> None:
    ctx = JobContext("job-x", 1, "w", app.state.store, settings)
    seen: list[tuple[str, int, CaptureWindow]] = []

    def hook(event: ExecutionEvent, window: CaptureWindow) -> None:
        seen.append((event.kind, event.index, window))
        assert window.viewpoint == event.index
        assert np.max(np.abs(np.array(event.q_rad) - window.q_rad)) < np.radians(0.01)
        if event.kind == "capture_stopped":
            ctx.cancel_event.set()  # cancel after the first viewpoint

    req = ExecuteJobRequest(kind="execute", motion_job_id=motion_job["id"], dwell_scale=0.05)
    with pytest.raises(JobCancelled, match="ramped to a halt"):
        run_execute(req, ctx, on_capture=hook)
    first = motion_job["result"]["order"][0]
    assert [(k, i) for k, i, _ in seen] == [("capture_started", first), ("capture_stopped", first)]
    assert {a.name for a in ctx.artifacts} == {"execution_log.csv", "events.json"}


def test_unusable_plan_references_are_input_errors(
    app: Any, settings: Any, client: Any, run_jobs: Any
) -> None:
    ctx = JobContext("job-y", 1, "w", app.state.store, settings)
    with pytest.raises(JobInputError, match="no motion or inspection job"):
        run_execute(ExecuteJobRequest(kind="execute", motion_job_id="nope"), ctx)
    diag = _run(client, run_jobs, {"kind": "diagnostic", "options": {"steps": 1}})
    with pytest.raises(JobInputError, match="motion_job_id"):
        run_execute(ExecuteJobRequest(kind="execute", motion_job_id=diag["id"]), ctx)
