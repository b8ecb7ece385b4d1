"""``measured_inspection``: ``thermoplan demo``'s measured pipeline on a part, as a job.

On a stored part (an uploaded mesh with the request's nominal wall) the pipeline is
``service.virtual.demo.part_inspection``'s: the frame's FEMU design and hidden defect need
its Table 2 walls. The verdict is judged on the mapped result (``service.virtual.verdict``); the report folder
(report.html with the verdict on its first screen, summary.json, GLBs, figures, the executed
trajectory) becomes the job's artifacts.
"""

from __future__ import annotations

import hashlib
import io
import tempfile
from dataclasses import replace
from importlib.metadata import version
from pathlib import Path

import numpy as np

from api_schemas.kinds.measured_inspection import (
    MeasuredInspectionFiguresModel,
    MeasuredInspectionJobRequest,
    MeasuredInspectionResultModel,
)
from api_schemas.parts import StoredPartRef
from api_schemas.traceability import CONTRACT_VERSION, TraceModel
from planning.parts import Part
from service.jobs.context import JobContext
from service.jobs.inputs import load_job_part
from service.jobs.registry import JobKind
from service.jobs.trace import request_hash
from service.virtual.demo import run_demo
from service.virtual.demo.part_inspection import PartInspection, inspect_part
from service.virtual.demo.virtual import DemoResult
from service.virtual.twin.inspect import VirtualInspection
from service.virtual.verdict import inspection_map

__all__ = ["KIND", "input_hashes", "map_npz", "run"]

_MEDIA = {".json": "application/json", ".html": "text/html", ".png": "image/png",
          ".glb": "model/gltf-binary", ".csv": "text/csv"}  # fmt: skip


def input_hashes(request: MeasuredInspectionJobRequest, part: Part) -> dict[str, str]:
    """SHA-256 of the request's canonical JSON (``service.jobs.trace.request_hash``) and of
    the part's mesh (vertices, faces)."""
    mesh = part.mesh
    geometry = (
        np.ascontiguousarray(mesh.vertices, dtype="<f8").tobytes()
        + np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes()
    )
    return {"request": request_hash(request), "part": hashlib.sha256(geometry).hexdigest()}


def _stored_part(request: MeasuredInspectionJobRequest, ctx: JobContext) -> Part:
    """The uploaded part with the request's nominal wall on every face."""
    assert isinstance(request.part, StoredPartRef) and request.nominal_wall_m is not None
    part = load_job_part(request.part, ctx)
    return replace(part, face_thickness_m=np.full(part.n_faces, request.nominal_wall_m))


def _inspect(
    request: MeasuredInspectionJobRequest, ctx: JobContext, out: Path
) -> DemoResult | PartInspection:
    """The demo's pipeline on the frame, ``inspect_part``'s on a stored part."""
    if isinstance(request.part, StoredPartRef):
        return inspect_part(_stored_part(request, ctx), out, request.criteria, ctx.progress,
                            quick=request.quick)  # fmt: skip
    return run_demo(
        out,
        progress=ctx.progress,
        seed=request.seed,
        quick=request.quick,
        femu=request.femu,
        executor=ctx.executor if request.femu else None,
        criteria=request.criteria,
        defect=request.twin_defect,
    )


def map_npz(part: Part, vi: VirtualInspection) -> bytes:
    """``inspection_map.npz``: the per-face maps the verdict was judged on (SI, part frame):
    areas_m2, centres_m, labels (index into label_names), nominal_m, wall_m (NaN unresolved),
    seen, defect; so a client can recompute every criterion."""
    m = inspection_map(part, vi.face_thickness_m, vi.mesh_map.face_view, vi.face_defect)
    buf = io.BytesIO()
    np.savez_compressed(buf, areas_m2=m.face_areas_m2, centres_m=m.face_centres_m,
                        labels=m.face_labels, label_names=np.array(m.label_names),
                        nominal_m=m.nominal_m, wall_m=m.wall_m, seen=m.seen, defect=m.defect)  # fmt: skip
    return buf.getvalue()


def run(request: MeasuredInspectionJobRequest, ctx: JobContext) -> MeasuredInspectionResultModel:
    with tempfile.TemporaryDirectory(prefix="thermoplan-inspection-") as tmp:
        out = Path(tmp)
        result = _inspect(request, ctx, out)
        for f in result.files:
            if f.is_file() and f.parent == out:
                ctx.add_artifact(f.name, _MEDIA.get(f.suffix, "application/octet-stream"),
                                 f.read_bytes())  # fmt: skip
    assert result.verdict is not None and result.inspection is not None
    plan, vi = result.plan, result.inspection
    part = plan.cell.part
    ctx.add_artifact("inspection_map.npz", "application/octet-stream", map_npz(part, vi))
    called = float(np.asarray(part.mesh.area_faces)[vi.face_defect].sum())
    figures = MeasuredInspectionFiguresModel(
        viewpoints=len(plan.coverage.viewpoints),
        area_coverage=float(plan.coverage.area_coverage),
        cycle_time_s=float(plan.motion.cycle_time_s),
        measured_face_fraction=float(np.isfinite(vi.face_thickness_m).mean()),
        defect_called_area_m2=called,
    )
    trace = TraceModel(
        serial_number=request.serial_number,
        order_id=request.order_id,
        station=request.station,
        operator=request.operator,
        software_version=version("thermoplan"),
        contract_version=CONTRACT_VERSION,
        provenance=None,  # the demo cell: nothing calibrated or registered
        input_hashes=input_hashes(request, part),
    )
    return MeasuredInspectionResultModel(verdict=result.verdict, figures=figures, trace=trace)


KIND = JobKind(
    name="measured_inspection",
    request_model=MeasuredInspectionJobRequest,
    result_model=MeasuredInspectionResultModel,
    run=run,
    summary="Measured inspection of a part: plan, execute, analyse, map, verdict.",
)
