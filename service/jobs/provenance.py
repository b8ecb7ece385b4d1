"""The provenance block of a job result: which calibration and registration the job's cell was
built from, with their residuals. Every kind that loads a cell (or runs a plan made in one)
fills its result's ``provenance`` here."""

from __future__ import annotations

from api_schemas.provenance import ProvenanceModel
from service.jobs.context import JobContext
from service.jobs.inputs import stored_cell

__all__ = ["cell_provenance", "job_provenance"]


def cell_provenance(cell_id: str | None, ctx: JobContext) -> ProvenanceModel | None:
    """The calibration and registration of stored cell ``cell_id`` (None: the default cell)."""
    if cell_id is None:
        return None
    cell = stored_cell(cell_id, ctx)
    return ProvenanceModel(
        cell_id=cell_id,
        tool_calibration=None if cell.tool is None else cell.tool.calibration,
        part_registration=cell.part_registration,
    )


def job_provenance(job_id: str, ctx: JobContext) -> ProvenanceModel | None:
    """The provenance an earlier job's result carries (what a job running its plan inherits)."""
    rec = ctx.store.get_job(job_id)
    block = None if rec is None or rec.result is None else rec.result.get("provenance")
    return None if block is None else ProvenanceModel.model_validate(block)
