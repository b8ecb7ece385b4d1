"""``simulation``: run a thermal forward model; the record becomes an analysable thermogram."""

from __future__ import annotations

from api_schemas.kinds.simulation import SimulationJobRequest, SimulationResultModel
from service.jobs.context import JobContext
from service.jobs.outputs import store_thermogram, thermogram_npz
from service.jobs.registry import JobKind
from thermal.simulate import simulate_spec, thermogram_summary


def run(request: SimulationJobRequest, ctx: JobContext) -> SimulationResultModel:
    ctx.progress("simulate", 0.0, f"model {request.spec.model}")
    tg = simulate_spec(request.spec, progress=ctx.progress)
    summary = thermogram_summary(tg)
    data = thermogram_npz(tg)
    ctx.add_artifact("thermogram.npz", "application/octet-stream", data)
    # Also stored as a thermogram resource, so an analysis job can take it by id.
    digest = store_thermogram(tg, f"simulation-{ctx.job_id}", ctx, data)
    return SimulationResultModel(summary=summary, thermogram_id=digest)


KIND = JobKind(
    name="simulation",
    request_model=SimulationJobRequest,
    result_model=SimulationResultModel,
    run=run,
    summary="Thermal forward model of the laminate under the lamp pulse.",
)
