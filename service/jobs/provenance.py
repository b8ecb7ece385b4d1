"""The provenance block of a job result: which calibration and registration the job's cell was
built from, with their residuals. Every kind that loads a cell (or runs a plan made in one)
fills its result's ``provenance`` here."""

from __future__ import annotations

from api_schemas.provenance import CameraProvenanceModel, ProvenanceModel
from service.jobs.context import JobContext
from service.jobs.inputs import load_calibration_job, stored_cell

__all__ = ["cell_provenance", "job_provenance"]


def cell_provenance(
    cell_id: str | None, ctx: JobContext, calibration_job_id: str | None = None
) -> ProvenanceModel | None:
    """The calibration and registration of stored cell ``cell_id`` and the camera calibration
    ``calibration_job_id`` (None: the default cell and camera, nothing measured)."""
    if cell_id is None and calibration_job_id is None:
        return None
    cell = None if cell_id is None else stored_cell(cell_id, ctx)
    camera = None
    if calibration_job_id is not None:
        intrinsics = load_calibration_job(calibration_job_id, ctx).intrinsics
        assert intrinsics is not None  # load_calibration_job refuses a job without
        camera = CameraProvenanceModel(
            job_id=calibration_job_id, reprojection_rms_px=intrinsics.rms_px
        )
    return ProvenanceModel(
        cell_id=cell_id,
        camera=camera,
        tool_calibration=None if cell is None or cell.tool is None else cell.tool.calibration,
        part_registration=None if cell is None else cell.part_registration,
    )


def job_provenance(job_id: str, ctx: JobContext) -> ProvenanceModel | None:
    """The provenance an earlier job's result carries (what a job running its plan inherits)."""
    rec = ctx.store.get_job(job_id)
    block = None if rec is None or rec.result is None else rec.result.get("provenance")
    return None if block is None else ProvenanceModel.model_validate(block)
