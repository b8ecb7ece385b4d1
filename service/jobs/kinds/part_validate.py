"""``part_validate``: validate a large uploaded part in the background (see service.partcheck)."""

from __future__ import annotations

from api_schemas.kinds.part_validate import PartValidateJobRequest, PartValidateResultModel
from planning.errors import PartError
from service.errors import JobInputError
from service.jobs.context import JobContext
from service.jobs.registry import JobKind
from service.partcheck import check_stored_part

__all__ = ["KIND"]


def run(request: PartValidateJobRequest, ctx: JobContext) -> PartValidateResultModel:
    ctx.progress("validate", 0.0, f"part {request.part_id[:12]}")
    try:
        body = check_stored_part(ctx.store, ctx.settings, request.part_id)
    except PartError as exc:
        raise JobInputError(f"the part mesh is invalid: {exc}") from exc
    return PartValidateResultModel(
        part_id=request.part_id, n_faces=body["n_faces"], warnings=body["warnings"]
    )


KIND = JobKind(
    name="part_validate",
    request_model=PartValidateJobRequest,
    result_model=PartValidateResultModel,
    run=run,
    summary="Validate and orient a large uploaded part; the outcome goes to the part resource.",
)
