"""``inspection``: the planning stages chained (coverage -> sequencing -> motion -> timing)."""

from __future__ import annotations

from api_schemas.inspection import InspectionPlanModel
from api_schemas.jobs import InspectionJobRequest
from service.jobs.context import JobContext
from service.jobs.inputs import cell_camera, load_part_and_cell
from service.jobs.kinds.coverage import viewpoints_csv
from service.jobs.krl import motion_plan_krl
from service.jobs.registry import JobKind


def run(request: InspectionJobRequest, ctx: JobContext) -> InspectionPlanModel:
    from planning.coverage import CoverageOptions
    from planning.export.glb import plan_glb
    from planning.motion import MotionPlanOptions
    from planning.pipeline import plan_inspection

    part, cell = load_part_and_cell(request.part, request.cell_id, ctx)
    opts = request.options
    plan = plan_inspection(
        part,
        cell=cell,
        camera=cell_camera(request.cell_id, opts.coverage, ctx),
        coverage_options=CoverageOptions.from_schema(opts.coverage),
        motion_options=MotionPlanOptions.from_schema(opts.motion),
        progress=ctx.progress,
    )
    model = plan.to_schema()
    ctx.add_artifact("viewpoints.csv", "text/csv", viewpoints_csv(model.coverage))
    ctx.add_artifact("trajectory.csv", "text/csv", plan.motion.samples_csv(0.012).encode())
    ctx.add_artifact("program.src", "text/plain", motion_plan_krl(model.motion).encode())
    ctx.add_artifact(
        "part.glb", "model/gltf-binary", bytes(cell.world_mesh_of_part().export(file_type="glb"))
    )
    ctx.add_artifact("part_emissivity.glb", "model/gltf-binary", plan_glb(plan, "emissivity"))
    return model


KIND = JobKind(
    name="inspection",
    request_model=InspectionJobRequest,
    result_model=InspectionPlanModel,
    run=run,
    summary="Complete inspection plan: views, order, collision-free timed motion.",
)
