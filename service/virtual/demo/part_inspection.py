"""The measured inspection of a part that is not the demo frame (an uploaded mesh).

The demo's pipeline without what only the frame has: its Table 2 walls (the FEMU sequence
design and the laminate fit are scored on them) and its hidden delamination. The plan is
executed on the RSI controller simulator, the digital twin records every view of the sound
part with the paper's sequence and laminate, the records are analysed, mapped and judged.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.inspection import InspectionOptionsModel
from api_schemas.verdict import AcceptanceCriteriaModel, VerdictModel
from planning.camera import Camera
from planning.export import trajectory_csv
from planning.parts import Part
from planning.pipeline import InspectionPlan, plan_inspection
from service.virtual.demo.execution import execute_on_simulator
from service.virtual.demo.virtual import quick_plan_options, twin_options
from service.virtual.twin import DigitalTwin
from service.virtual.twin.inspect import VirtualInspection, inspect_virtually
from service.virtual.verdict import evaluate

__all__ = ["PartInspection", "inspect_part"]

Progress = Callable[[str, float, str], None]


@dataclass(frozen=True, eq=False)
class PartInspection:
    plan: InspectionPlan
    inspection: VirtualInspection
    verdict: VerdictModel
    files: tuple[Path, ...]


def inspect_part(
    part: Part,
    out_dir: Path,
    criteria: AcceptanceCriteriaModel,
    progress: Progress | None = None,
    quick: bool = False,
) -> PartInspection:
    """Plan, execute, record (twin), analyse, map and judge ``part`` (its nominal wall per
    face is the twin's wall and the verdict's reference); files written to ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda stage, fraction, message: None)
    options = quick_plan_options() if quick else InspectionOptionsModel()
    plan = plan_inspection(
        part, options=options, progress=lambda s, f, m: report(s, 0.01 + 0.44 * f, m)
    )
    report("execute", 0.46, "streaming the plan over RSI to the controller simulator")
    # dwells at 2 %: the robot still stops and triggers at every viewpoint, in seconds
    executed = execute_on_simulator(plan, out_dir, dwell_scale=0.02)
    twin = DigitalTwin(part, plan.cell, Camera(), twin_options(quick, lamp=options.lamp))
    analysis = AnalysisOptionsModel(method="model", cold_frames=twin.options.sampling.cold_frames)
    vi = inspect_virtually(
        part,
        twin,
        list(executed.poses),
        analysis,
        progress=lambda s, f, m: report("twin", 0.5 + 0.45 * f, m),
    )
    verdict = evaluate(
        vi.inspection_map(part),
        criteria,
    )
    report("report", 0.96, "summary.json, the plan and the trajectory")
    summary = {
        "part": {"name": part.name, "sha256": part.sha256, "faces": int(part.mesh.faces.shape[0])},
        "verdict": verdict.model_dump(mode="json"),
        "execution": executed.summary,
        "measured_face_fraction": float(np.isfinite(vi.face_thickness_m).mean()),
    }
    files = [out_dir / "summary.json", out_dir / "inspection_plan.json",
             out_dir / "trajectory_12ms.csv"]  # fmt: skip
    files[0].write_text(json.dumps(summary, indent=2))
    files[1].write_text(plan.to_schema().model_dump_json(indent=2))
    files[2].write_text(trajectory_csv(plan.motion.trajectory, dt=0.012))
    report("done", 1.0, f"wrote {len(files)} files to {out_dir}")
    return PartInspection(plan, vi, verdict, tuple(files))
