"""``sequence``: order a coverage job's viewpoints (GTSP over the IK branches)."""

from __future__ import annotations

from api_schemas.kinds.sequence import SequenceJobRequest, SequenceResultModel
from planning.sequencing import sequence_viewpoints
from service.errors import JobInputError
from service.jobs.context import JobContext
from service.jobs.inputs import load_coverage_job, robot
from service.jobs.provenance import cell_provenance
from service.jobs.registry import JobKind


def run(request: SequenceJobRequest, ctx: JobContext) -> SequenceResultModel:
    coverage, source = load_coverage_job(request.coverage_job_id, ctx)
    branches = [list(v.q_branches) for v in coverage.viewpoints]
    if not branches:
        raise JobInputError(f"coverage_job_id: job {request.coverage_job_id} has no viewpoints")
    ctx.progress("sequence", 0.0, f"{len(branches)} viewpoints")
    rob = robot()
    res = sequence_viewpoints(
        branches,
        rob.home,
        rob.limits,
        time_limit_s=request.options.time_limit_s,
        seed=request.options.seed,
    )
    ctx.progress("sequence", 1.0, f"cost {res.cost_s:.2f} s")
    model = res.to_schema()
    return model.model_copy(
        update={"provenance": cell_provenance(source.cell_id, ctx, source.calibration_job_id)}
    )


KIND = JobKind(
    name="sequence",
    request_model=SequenceJobRequest,
    result_model=SequenceResultModel,
    run=run,
    summary="Order viewpoints and choose IK branches (joint-space GTSP).",
)
