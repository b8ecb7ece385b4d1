"""``registration``: the part's pose in the cell from a depth scan.

The part and the cell are read here (``ctx.store.get_resource``; demo parts straight from
``planning.parts``); the nominal pose is the cell's placement of the part. The result is
``REG.json``; put ``world_from_part`` into the cell's ``layout.part_pose`` and the fit into
``part_registration``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from api_schemas.jobs import DemoPartRef, PartRef
from api_schemas.kinds.registration import RegistrationJobRequest, RegistrationResultModel
from service.jobs.context import JobContext, JobInputError
from service.jobs.registry import JobKind

__all__ = ["KIND", "load_part", "nominal_part_pose", "run"]


def load_part(ref: PartRef, ctx: JobContext) -> Any:
    """The ``planning.parts.Part`` of a demo or stored part reference."""
    from planning import parts

    if isinstance(ref, DemoPartRef):
        factory: dict[str, Callable[[], Any]] = {
            "bicycle-frame": parts.bicycle_frame,
            "plate": parts.plate,
            "tube": parts.tube,
        }
        return factory[ref.demo]()
    rec = ctx.store.get_resource("part", ref.part_id)
    if rec is None:
        raise JobInputError(f"part.part_id: no part {ref.part_id} is stored (was it deleted?)")
    body = rec.body
    path = ctx.settings.data_dir / "parts" / f"{ref.part_id}.{body['file_type']}"
    return parts.load_part(path, body["units"], file_type=body["file_type"], name=body["name"])


def nominal_part_pose(part: Any, cell_id: str | None, ctx: JobContext) -> np.ndarray:
    """world_from_part (4, 4) of the cell's layout (default cell when ``cell_id`` is None)."""
    from api_schemas.robot import CellSpecModel
    from planning.cell.spec import CellSpec, default_part_pose

    if cell_id is None:
        return default_part_pose(part)
    rec = ctx.store.get_resource("cell", cell_id)
    if rec is None:
        raise JobInputError(f"cell_id: no cell {cell_id} is stored")
    layout = CellSpecModel.model_validate(rec.body.get("layout", {}))
    return default_part_pose(part, CellSpec.from_schema(layout))


def run(request: RegistrationJobRequest, ctx: JobContext) -> RegistrationResultModel:
    from planning.registration import register_scan

    ctx.progress("load", 0.0, "loading the part")
    part = load_part(request.part, ctx)
    nominal = nominal_part_pose(part, request.cell_id, ctx)
    ctx.progress("register", 0.2, f"{len(request.scan_points_m)} scan points")
    result = register_scan(
        np.asarray(request.scan_points_m, dtype=np.float64), part.mesh, nominal, request.options
    )
    ctx.add_artifact(
        "registration.json", "application/json", result.model_dump_json(indent=2).encode()
    )
    ctx.progress("register", 1.0, f"fitness {result.fitness:.2f}")
    return result


KIND = JobKind(
    name="registration",
    request_model=RegistrationJobRequest,
    result_model=RegistrationResultModel,
    run=run,
    summary="Register a depth scan of the part: the part's pose in the cell, fitness, RMSE.",
)
