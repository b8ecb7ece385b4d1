"""``part_check``: load a part (demo or uploaded) and summarise its geometry."""

from __future__ import annotations

import io

import numpy as np

from api_schemas.kinds.part_check import PartCheckJobRequest, PartCheckResultModel
from service.jobs.context import JobContext
from service.jobs.inputs import load_job_part
from service.jobs.registry import JobKind


def run(request: PartCheckJobRequest, ctx: JobContext) -> PartCheckResultModel:
    ctx.progress("load", 0.0, "loading the part")
    part = load_job_part(request.part, ctx)
    ctx.progress("summarise", 0.5, f"{part.n_faces} faces")
    areas = np.asarray(part.face_areas, dtype=np.float64)
    lo, hi = np.asarray(part.bounds, dtype=np.float64)
    result = PartCheckResultModel(
        name=part.name,
        n_vertices=len(part.mesh.vertices),
        n_faces=part.n_faces,
        area_m2=float(areas.sum()),
        bounds_m=(
            (float(lo[0]), float(lo[1]), float(lo[2])),
            (float(hi[0]), float(hi[1]), float(hi[2])),
        ),
        watertight=bool(part.mesh.is_watertight),
        label_area_m2={k: float(v) for k, v in part.area_by_label().items()},
        mean_thickness_m=float((areas * part.face_thickness_m).sum() / max(areas.sum(), 1e-300)),
    )
    n = request.options.sample_points
    if n:
        # trimesh's seeded sampler: same seed, same points.
        points, faces = part.mesh.sample(n, return_index=True, seed=request.options.seed)
        buf = io.StringIO()
        buf.write("x_m,y_m,z_m,face\n")
        for p, f in zip(points, faces, strict=True):
            buf.write(f"{p[0]:.9g},{p[1]:.9g},{p[2]:.9g},{int(f)}\n")
        ctx.add_artifact("points.csv", "text/csv", buf.getvalue().encode())
    ply = part.mesh.export(file_type="ply")
    assert isinstance(ply, bytes)  # binary PLY
    ctx.add_artifact("part.ply", "application/octet-stream", ply)
    ctx.progress("summarise", 1.0, "done")
    return result


KIND = JobKind(
    name="part_check",
    request_model=PartCheckJobRequest,
    result_model=PartCheckResultModel,
    run=run,
    summary="Load a part and summarise its geometry (area, bounds, labels).",
)
