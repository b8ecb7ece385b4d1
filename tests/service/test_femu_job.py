"""The ``femu`` job kind: end to end through the API, progress per batch, cancel between batches."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

from api_schemas.kinds.femu import FemuJobRequest, FemuResultModel
from service.errors import JobCancelled
from service.jobs.context import JobContext
from service.jobs.kinds.femu import run
from service.settings import Settings

DESIGN = {
    "laminate": {"preset": "paper_cfrp"},
    "mode": "design",
    "parameters": {"pulse_s": [2, 20], "cooling_s": [3, 30]},
    "target_thickness_m": 2.05e-3,
    "budget": 16,
}


@pytest.mark.slow
def test_femu_job_through_the_api(client: Any, run_jobs: Any) -> None:
    r = client.post("/v1/jobs", json={"kind": "femu", "spec": DESIGN})
    assert r.status_code == 202, r.text
    assert run_jobs() == 1
    job = client.get(f"/v1/jobs/{r.json()['id']}").json()
    assert job["state"] == "succeeded", job.get("error")
    res = FemuResultModel.model_validate(job["result"])
    assert res.kind == "femu" and res.fe_calls <= 16 and res.design is not None
    assert set(job["artifacts"]) >= {"result.json", "convergence.png"}
    stored = client.get(f"/v1/jobs/{job['id']}/artifacts/result.json").json()
    assert stored["fe_calls"] == res.fe_calls


def test_material_job_needs_a_stored_thermogram(client: Any, run_jobs: Any) -> None:
    spec = {
        "laminate": {"preset": "paper_cfrp"},
        "mode": "material",
        "parameters": {"diffusivity_m2s": [2e-7, 8e-7]},
        "budget": 10,
    }
    r = client.post("/v1/jobs", json={"kind": "femu", "spec": spec})
    assert r.status_code == 202, r.text
    run_jobs()
    job = client.get(f"/v1/jobs/{r.json()['id']}").json()
    assert job["state"] == "failed"
    assert "measured_thermogram_id" in job["error"]["detail"]


def _ctx(settings: Settings, store: Any, executor: ThreadPoolExecutor) -> JobContext:
    return JobContext("j1", 1, "w1", store, settings, _executor=executor)


def test_progress_per_batch_and_cancel_between_batches(app: Any, settings: Settings) -> None:
    request = FemuJobRequest.model_validate({"kind": "femu", "spec": {**DESIGN, "budget": 40}})
    reports: list[dict[str, Any]] = []
    with ThreadPoolExecutor(2) as pool:
        ctx = _ctx(settings, app.state.store, pool)
        original = ctx.progress

        def progress(stage: str, fraction: float, message: str = "") -> None:
            reports.append({"fraction": fraction, "message": message})
            if len(reports) == 3:  # the start, then two FE batches: cancel now
                ctx.cancel_event.set()
            original(stage, fraction, message)

        ctx.progress = progress  # type: ignore[method-assign]
        with pytest.raises(JobCancelled):
            run(request, ctx)
    assert [r["message"].split(":")[0] for r in reports[1:]] == ["batch 1", "batch 2"]
    assert reports[1]["fraction"] == 5 / 40  # the central-composite batch: 4 corners + centre
    assert not ctx.artifacts


def test_job_uses_the_context_executor(app: Any, settings: Settings) -> None:
    request = FemuJobRequest.model_validate({"kind": "femu", "spec": DESIGN})
    used: list[str] = []

    class Spy(ThreadPoolExecutor):
        def map(self, fn, *iterables, **kwargs):  # type: ignore[no-untyped-def, override]
            used.append(threading.current_thread().name)
            return super().map(fn, *iterables, **kwargs)

    with Spy(2) as pool:
        res = run(request, _ctx(settings, app.state.store, pool))
    assert len(used) == res.fe_batches >= 2
