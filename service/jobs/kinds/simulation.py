"""``simulation``: run a thermal forward model; the record becomes an analysable thermogram."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from api_schemas.kinds.simulation import SimulationJobRequest, SimulationResultModel
from service.jobs.context import JobContext
from service.jobs.registry import JobKind
from thermal.io import write_thermogram
from thermal.simulate import simulate_spec, thermogram_summary


def run(request: SimulationJobRequest, ctx: JobContext) -> SimulationResultModel:
    ctx.progress("simulate", 0.0, f"model {request.spec.model}")
    tg = simulate_spec(request.spec, progress=ctx.progress)
    summary = thermogram_summary(tg)
    with tempfile.TemporaryDirectory() as tmp:
        data = write_thermogram(tg, Path(tmp) / "thermogram.npz").read_bytes()
    ctx.add_artifact("thermogram.npz", "application/octet-stream", data)
    # Also stored as a thermogram resource, so an analysis job can take it by id.
    digest = ctx.blobs.put("thermogram", data, "npz")
    n, h, w = tg.frames.shape
    ctx.store.put_resource(
        "thermogram",
        digest,
        {
            "id": digest,
            "name": f"simulation-{ctx.job_id}",
            "file_type": "npz",
            "size_bytes": len(data),
            "n_frames": int(n),
            "height": int(h),
            "width": int(w),
            "frame_rate_hz": float(tg.frame_rate_hz),
            "created_at": time.time(),
        },
    )
    return SimulationResultModel(summary=summary, thermogram_id=digest)


KIND = JobKind(
    name="simulation",
    request_model=SimulationJobRequest,
    result_model=SimulationResultModel,
    run=run,
    summary="Thermal forward model of the laminate under the lamp pulse.",
)
