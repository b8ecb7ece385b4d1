"""``diagnostic``: exercises a deployment's workers (progress, cancel, artifacts, failure)."""

from __future__ import annotations

import json
import time

from api_schemas.kinds.diagnostic import DiagnosticJobRequest, DiagnosticResultModel
from service.errors import JobInputError
from service.jobs.context import JobContext
from service.jobs.registry import JobKind


def run(request: DiagnosticJobRequest, ctx: JobContext) -> DiagnosticResultModel:
    opts = request.options
    t0 = time.monotonic()
    for i in range(opts.steps):
        # Sleep in short slices so a cancel is honoured within ~50 ms.
        deadline = t0 + opts.duration_s * (i + 1) / opts.steps
        while (left := deadline - time.monotonic()) > 0:
            time.sleep(min(left, 0.05))
            ctx.check_cancelled()
        ctx.progress("diagnostic", (i + 1) / opts.steps, f"step {i + 1} of {opts.steps}")
    if opts.fail:
        raise JobInputError("options.fail: the diagnostic job was asked to fail")
    result = DiagnosticResultModel(steps=opts.steps, attempt=ctx.attempt, worker_id=ctx.worker_id)
    ctx.add_artifact(
        "diagnostic.json", "application/json", json.dumps(result.model_dump()).encode()
    )
    return result


KIND = JobKind(
    name="diagnostic",
    request_model=DiagnosticJobRequest,
    result_model=DiagnosticResultModel,
    run=run,
    summary="Smoke test of the worker pipeline; plans nothing.",
)
