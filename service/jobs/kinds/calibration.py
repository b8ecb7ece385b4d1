"""``calibration``: camera intrinsics from target observations, hand-eye from pose pairs.

With ``cell_id`` the calibrated mount replaces the camera mount of the cell's tool (the
stored ``tool`` when the cell has one, else the designed tool); the result's ``tool`` is what
to put into the cell resource. The cell is read here with ``ctx.store.get_resource``.
"""

from __future__ import annotations

import numpy as np

from api_schemas.kinds.calibration import CalibrationJobRequest, CalibrationResultModel
from api_schemas.robot import ToolCalibrationModel, ToolConfigModel
from planning.calibration import (
    calibrate_from_points,
    calibrate_hand_eye,
    camera_from_intrinsics,
    pairs_from_model,
)
from planning.robot import ThermographyTool
from service.errors import JobInputError
from service.jobs.context import JobContext
from service.jobs.registry import JobKind

__all__ = ["KIND", "run"]


def _cell_tool(cell_id: str | None, ctx: JobContext) -> ToolConfigModel | None:
    if cell_id is None:
        return None
    rec = ctx.store.get_resource("cell", cell_id)
    if rec is None:
        raise JobInputError(f"cell_id: no cell {cell_id} is stored")
    tool = rec.body.get("tool")
    return None if tool is None else ToolConfigModel.model_validate(tool)


def run(request: CalibrationJobRequest, ctx: JobContext) -> CalibrationResultModel:

    intrinsics = hand_eye = tool = None
    if request.observations is not None:
        obs = request.observations
        ctx.progress("intrinsics", 0.0, f"{len(obs.image_points_px)} views")
        intrinsics = calibrate_from_points(
            [np.asarray(v, dtype=np.float64) for v in obs.image_points_px],
            (obs.width_px, obs.height_px),
            request.camera_options,
        )
        ctx.add_artifact(
            "intrinsics.json", "application/json", intrinsics.model_dump_json(indent=2).encode()
        )
    ctx.check_cancelled()
    if request.pairs is not None:
        ctx.progress("hand_eye", 0.5, f"{len(request.pairs.world_from_flange)} pairs")
        wf, ct = pairs_from_model(request.pairs)
        hand_eye = calibrate_hand_eye(wf, ct, request.hand_eye_options)
        ctx.add_artifact(
            "hand_eye.json", "application/json", hand_eye.model_dump_json(indent=2).encode()
        )
        stored = _cell_tool(request.cell_id, ctx)
        base = ThermographyTool() if stored is None else ThermographyTool.from_schema(stored)
        calibration = ToolCalibrationModel(
            method=hand_eye.method,
            n_pairs=hand_eye.n_pairs,
            rotation_rms_rad=hand_eye.rotation_rms_rad,
            translation_rms_m=hand_eye.translation_rms_m,
            intrinsics_rms_px=None if intrinsics is None else intrinsics.rms_px,
            job_id=ctx.job_id,
        )
        tool = base.with_calibrated_camera(
            np.array(hand_eye.flange_from_camera), calibration
        ).to_schema()
    ctx.progress("done", 1.0, "calibrated")
    camera = None if intrinsics is None else camera_from_intrinsics(intrinsics)
    return CalibrationResultModel(
        intrinsics=intrinsics, hand_eye=hand_eye, camera=camera, tool=tool
    )


KIND = JobKind(
    name="calibration",
    request_model=CalibrationJobRequest,
    result_model=CalibrationResultModel,
    run=run,
    summary="Camera intrinsics from target points and hand-eye mount from pose pairs.",
)
