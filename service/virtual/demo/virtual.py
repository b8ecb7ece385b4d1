"""The virtual inspection behind ``make demo``: plan the demo frame, simulate what the camera
would record on each tube, recover the wall thickness, and write pictures and JSON.

The 1-D check simulates each Table 2 tube's nominal wall with the 1-D FE model with nonlinear
radiation under the paper's protocol and the contract's lamp (``api_schemas.lamp``), adds 50 mK
NETD and recovers the wall with both thickness methods (the model-based one inverts the exact
quadrupole model: a different model and discretisation, the same laminate).

With FEMU (the default), the sequence the robot dwells and the twin records is designed per
Table 2 tube under the twin's own lighting from the planned poses, each candidate scored on
mismatched forward models (``service.virtual.demo.design``); the laminate is then fitted on the seat
tube's reference area of one twin record, and every view is processed with the fitted laminate
and the design's analysis window.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.coverage import CandidateOptionsModel, CoverageOptionsModel
from api_schemas.inspection import InspectionOptionsModel
from api_schemas.lamp import LampModel
from api_schemas.motion import MotionOptionsModel
from api_schemas.thermal import ExcitationModel, SamplingModel
from api_schemas.twin import TwinOptionsModel
from api_schemas.verdict import AcceptanceCriteriaModel, VerdictModel
from planning.camera import Camera
from planning.export import trajectory_csv
from planning.parts import Delamination, Part, bicycle_frame, defect_faces, thermal_thickness_m
from planning.pipeline import BaselinePlan, InspectionPlan, plan_baseline, plan_inspection
from service.virtual.demo.design import DesignedSequence, design_sequence, retimed
from service.virtual.demo.execution import Executed, execute_on_simulator
from service.virtual.demo.femu_summary import femu_convergence, femu_summary
from service.virtual.demo.figures import cell_figure, thermal_figure, trajectory_figure
from service.virtual.demo.material import REFERENCE_TUBE, ReferenceFit, fit_reference_material
from service.virtual.demo.report import inspection_summary, write_report_folder
from service.virtual.demo.tube_check import (
    COOLING_S,
    FRAME_RATE_HZ,
    PULSE_S,
    TABLE2_MM,
    simulate_tube_patch,
    thickness_study,
    with_mapped_walls,
)
from service.virtual.twin import DigitalTwin
from service.virtual.twin.camera import Fe3dPatch
from service.virtual.twin.evaluate import TABLE2, location_faces
from service.virtual.twin.flux import table2_fluxes
from service.virtual.twin.inspect import VirtualInspection, inspect_virtually
from service.virtual.twin.scenario import delamination_patch, demo_defect, table2_patches
from service.virtual.verdict import evaluate

__all__ = [
    "TABLE2_MM",
    "DemoResult",
    "quick_plan_options",
    "run_demo",
    "simulate_tube_patch",
    "twin_options",
    "view_analysis",
]

Progress = Callable[[str, float, str], None]

# FE runs per tube's FEMU design: the 4-D central-composite start is 17 runs, the default
# leaves the ARS 13 more; --quick designs 2 parameters (a 5-run start) in 10.
FEMU_BUDGET, FEMU_BUDGET_QUICK = 30, 10


@dataclass(frozen=True, eq=False)
class DemoResult:
    plan: InspectionPlan
    thickness_rows: tuple[dict[str, Any], ...]
    files: tuple[Path, ...]
    inspection: VirtualInspection | None = None
    execution: Executed | None = None
    sequence: DesignedSequence | None = None
    material: ReferenceFit | None = None
    paper_cycle_time_s: float | None = None  # the same plan dwelling the paper's protocol
    baseline: BaselinePlan | None = None  # plain greedy + nearest neighbour, same candidates
    verdict: VerdictModel | None = None  # the acceptance criteria judged on the mapped result


def quick_plan_options() -> InspectionOptionsModel:
    """Planning settings of ``--quick`` (tests): few candidates, at most 12 views, no local
    improvement or refinement; seconds instead of minutes, lower coverage."""
    cov = CoverageOptionsModel(
        candidates=CandidateOptionsModel(
            n_samples=300, tilts_rad=(0.0,), rolls_rad=(0.0,), refill_samples=0
        ),
        max_viewpoints=12,
        improve=False,
    )
    mot = MotionOptionsModel(sequencing_time_limit_s=1.0, refine_viewpoints=False)
    return InspectionOptionsModel(coverage=cov, motion=mot)


def twin_options(
    quick: bool, sequence: DesignedSequence | None = None, lamp: LampModel | None = None
) -> TwinOptionsModel:
    """The twin's sequence: the FEMU-designed one, else the paper's (40 Hz, 40 cold frames,
    5 s pulse, 20 s cooling) with ``lamp`` (default the contract's); 4 x 4 binning, 8 x 8 with
    ``quick`` (tests)."""
    binning = 8 if quick else 4
    if sequence is not None:
        return TwinOptionsModel(
            excitation=sequence.excitation, sampling=sequence.sampling, pixel_binning=binning
        )
    lp = lamp or LampModel()
    excitation = ExcitationModel(
        power_w=lp.power_w,
        pulse_s=PULSE_S,
        lag_s=lp.lag_s,
        footprint=lp.beam,
        enforce_bounds=False,  # the request's lamp may be set outside Table 1
    )
    if quick:
        rate = 10.0
        sampling = SamplingModel(
            frame_rate_hz=rate, duration_s=PULSE_S + COOLING_S, cold_frames=round(rate)
        )
        return TwinOptionsModel(excitation=excitation, sampling=sampling, pixel_binning=binning)
    return TwinOptionsModel(excitation=excitation, pixel_binning=binning)


def _twin(
    part: Part,
    plan: InspectionPlan,
    defect: Delamination | None,
    quick: bool,
    sequence: DesignedSequence | None = None,
    lamp: LampModel | None = None,
) -> DigitalTwin:
    """The cell's digital twin of the frame with the hidden defect (3-D FE over it, and at the
    Table 2 patches unless ``quick``), recording the designed sequence (else the paper's)."""
    return DigitalTwin(
        part,
        plan.cell,
        Camera(),
        twin_options(quick, sequence, lamp),
        thermal_thickness_m=thermal_thickness_m(part, [] if defect is None else [defect]),
        fe3d_patches=_fe3d_patches(part, plan, defect, quick),
    )


def _fe3d_patches(
    part: Part, plan: InspectionPlan, defect: Delamination | None, quick: bool
) -> tuple[Fe3dPatch, ...]:
    """The twin's 3-D regions: the delamination's always (its lateral flow is what the
    detection must see), the Table 2 locations' unless ``quick``."""
    walls = () if quick else table2_patches(part, plan.cell)
    return walls + (() if defect is None else (delamination_patch(part, plan.cell, defect),))


def _inspect(
    part: Part,
    twin: DigitalTwin,
    poses: list[np.ndarray],
    defect: Delamination | None,
    analysis: AnalysisOptionsModel,
    report: Progress,
) -> VirtualInspection:
    """The digital twin records every pose, the records are analysed and mapped, and the
    result is scored against the hidden defect."""
    return inspect_virtually(
        part,
        twin,
        poses,
        analysis,
        truth=None if defect is None else defect_faces(part, [defect]),
        depth_true_m=None if defect is None else defect.depth_m,
        progress=lambda s, f, m: report("twin", 0.55 + 0.35 * f, m),
    )


def _femu_design(
    part: Part,
    plan: InspectionPlan,
    quick: bool,
    seed: int,
    out_dir: Path,
    report: Progress,
    executor: Executor | None,
    lamp: LampModel,
) -> tuple[InspectionPlan, DesignedSequence]:
    """FEMU per Table 2 wall, lit as the twin lights it from the planned poses; the plan
    re-timed with the designed dwell. Without an executor the FE batches run on a local
    process pool of every core (FEMU's result is the same on any executor)."""
    if executor is None:
        with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            return _femu_design(part, plan, quick, seed, out_dir, report, pool, lamp)
    poses = [plan.coverage.viewpoints[k].pose for k in plan.motion.order]
    lighting = DigitalTwin(part, plan.cell, Camera(), twin_options(quick, lamp=lamp))
    fluxes = table2_fluxes(part, plan.cell, lighting, poses)
    walls = {
        loc.tube: float(np.median(part.face_thickness_m[location_faces(part, loc)]))
        for loc in TABLE2
    }
    sequence = design_sequence(
        walls,
        fluxes,
        lighting.options,
        budget=FEMU_BUDGET_QUICK if quick else FEMU_BUDGET,
        seed=seed,
        quick=quick,
        cache_dir=out_dir / "femu_cache",
        executor=executor,
        progress=lambda f, m: report("femu", 0.43 + 0.05 * f, m),
    )
    return retimed(plan, sequence.dwell), sequence


def run_demo(
    out_dir: Path,
    progress: Progress | None = None,
    seed: int = 0,
    quick: bool = False,
    execute: bool = True,
    femu: bool = True,
    executor: Executor | None = None,
    options: InspectionOptionsModel | None = None,
    criteria: AcceptanceCriteriaModel | None = None,
    defect: bool = True,
) -> DemoResult:
    """Plan, execute (RSI simulator) and evaluate the virtual inspection of the demo frame;
    write results to ``out_dir`` (with ``quick``, the planning settings of
    ``quick_plan_options`` and a coarse twin).

    ``femu`` (default on) designs the sequence with FEMU per Table 2 wall under the twin's
    own lighting from the planned poses (``service.virtual.demo.design``; the motion dwells it and
    the twin records it) and fits the laminate on a reference area of one twin record
    (``service.virtual.demo.material``; every view is processed with the fitted laminate). Off: the
    paper's sequence and the paper laminate. ``executor`` runs FEMU's FE batches (default: a
    local process pool). ``options`` are the planning options and the lamp (default
    ``quick_plan_options()`` with ``quick``, else the defaults); its ``lamp`` lights the twin
    and bounds the design's power.
    ``criteria`` are judged on the mapped result (default: the stated defaults of
    ``AcceptanceCriteriaModel``); ``defect`` off: the twin's frame is sound.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda stage, fraction, message: None)
    report("part", 0.0, "building the procedural CFRP bicycle frame")
    part = bicycle_frame(seed=seed)
    if options is None:
        options = quick_plan_options() if quick else InspectionOptionsModel()
    lamp = options.lamp
    plan, sequence, paper_cycle_s = _plan(
        part, options, femu, quick, seed, out_dir, report, executor
    )
    # after the design: the baseline dwells what our plan dwells
    report("baseline", 0.48, "the plain greedy + nearest-neighbour plan on the same candidates")
    baseline = plan_baseline(plan)
    executed = _execute(plan, out_dir, report) if execute else None
    poses = (
        list(executed.poses)
        if executed is not None
        else [plan.coverage.viewpoints[k].pose for k in plan.motion.order]
    )
    hidden = demo_defect(part) if defect else None
    twin = _twin(part, plan, hidden, quick, sequence, lamp)
    material = _updated_material(part, twin, poses, sequence, seed, report)
    vi = _inspect(part, twin, poses, hidden, view_analysis(twin, material, sequence), report)
    verdict = evaluate(
        vi.inspection_map(part),
        criteria or AcceptanceCriteriaModel(),
    )
    report("thermal", 0.91, "the 1-D check of the Table 2 walls (both methods)")
    rows, curves = thickness_study(part, seed)
    with_mapped_walls(rows, vi)
    result = DemoResult(
        plan,
        tuple(rows),
        (),
        vi,
        executed,
        sequence,
        material,
        paper_cycle_s if sequence is not None else None,
        baseline,
        verdict,
    )
    files = _write_files(out_dir, result, curves, hidden, quick, report, paper_cycle_s)
    report("done", 1.0, f"wrote {len(files)} files to {out_dir}")
    return replace(result, files=tuple(files))


def _execute(plan: InspectionPlan, out_dir: Path, report: Progress) -> Executed:
    report("execute", 0.48, "streaming the plan over RSI to the controller simulator")
    # dwells at 2 %: the robot still stops and triggers at every viewpoint, in seconds
    return execute_on_simulator(plan, out_dir, dwell_scale=0.02)


def _write_files(
    out_dir: Path,
    r: DemoResult,
    curves: dict[str, np.ndarray],
    hidden: Delamination | None,
    quick: bool,
    report: Progress,
    paper_cycle_s: float,
) -> list[Path]:
    """The figures, JSON and CSV, then the report folder (report.html, GLBs, summary.json)."""
    plan, rows, vi, sequence = r.plan, list(r.thickness_rows), r.inspection, r.sequence
    assert vi is not None and r.verdict is not None and r.baseline is not None
    report("figures", 0.95, "writing pictures and JSON")
    files = _write_outputs(out_dir, plan, rows, curves)
    report("report", 0.97, "FE snapshot, report.html, GLBs, summary.json")
    extra_summary = {"verdict": r.verdict.model_dump(mode="json"), **inspection_summary(vi, hidden)}
    extra_summary["baseline"] = r.baseline.summary()
    if sequence is not None:
        extra_summary["femu"] = femu_summary(sequence, r.material, plan, paper_cycle_s)
    if r.execution is not None:
        extra_summary["execution"] = r.execution.summary
    files += write_report_folder(
        out_dir,
        plan,
        rows,
        {"fig7": files[0].read_bytes(), "trajectory": files[1].read_bytes(),
         "thermal": files[2].read_bytes()},
        __doc__ or "",
        quick=quick,
        defect_faces=vi.face_defect,
        convergence=None if sequence is None else femu_convergence(sequence),
        extra_summary=extra_summary,
        face_thickness_m=vi.face_thickness_m,
    )  # fmt: skip
    return files


def _plan(
    part: Part,
    options: InspectionOptionsModel,
    femu: bool,
    quick: bool,
    seed: int,
    out_dir: Path,
    report: Progress,
    executor: Executor | None,
) -> tuple[InspectionPlan, DesignedSequence | None, float]:
    """The inspection plan (FEMU-designed when ``femu``), its sequence and the cycle time
    planned with the paper's dwell."""
    plan = plan_inspection(
        part,
        options=options,
        progress=lambda s, f, m: report(s, 0.01 + 0.41 * f, m),
    )
    sequence, paper_cycle_s = None, plan.motion.cycle_time_s  # planned with the paper's dwell
    if femu:
        report("femu", 0.43, "FEMU: the shortest sequence resolving every Table 2 wall")
        plan, sequence = _femu_design(
            part, plan, quick, seed, out_dir, report, executor, options.lamp
        )
    return plan, sequence, paper_cycle_s


def view_analysis(
    twin: DigitalTwin, material: ReferenceFit | None, sequence: DesignedSequence | None
) -> AnalysisOptionsModel:
    """The analysis of every view: with the fitted laminate and the design's window."""
    analysis = (
        AnalysisOptionsModel(method="model", cold_frames=twin.options.sampling.cold_frames)
        if material is None
        else material.analysis
    )
    if sequence is not None:  # the window the design was scored with
        d = sequence.analysis
        analysis = analysis.model_copy(update={"window": d.window, "extension": d.extension})
    return analysis


def _write_outputs(
    out_dir: Path, plan: InspectionPlan, rows: list[dict[str, Any]], curves: dict[str, np.ndarray]
) -> list[Path]:
    """The figures (cell emission map, trajectory, thermal check; the report embeds these
    first three in this order), the plan and thickness JSON and the 12 ms trajectory CSV."""
    files = [
        cell_figure(plan.cell, plan.coverage, out_dir / "cell_emission_map.png"),
        trajectory_figure(plan.motion, out_dir / "trajectory.png"),
    ]
    t = np.arange(next(iter(curves.values())).size) / FRAME_RATE_HZ
    files.append(thermal_figure(t, curves, rows, out_dir / "thickness.png"))
    plan_json = out_dir / "inspection_plan.json"
    plan_json.write_text(plan.to_schema().model_dump_json(indent=2))
    thick_json = out_dir / "thickness.json"
    thick_json.write_text(json.dumps(rows, indent=2))
    csv = out_dir / "trajectory_12ms.csv"
    csv.write_text(trajectory_csv(plan.motion.trajectory, dt=0.012))
    return [*files, plan_json, thick_json, csv]


def _updated_material(
    part: Part,
    twin: DigitalTwin,
    poses: list[np.ndarray],
    sequence: DesignedSequence | None,
    seed: int,
    report: Progress,
) -> ReferenceFit | None:
    """FEMU material updating on the reference tube's area of one twin record (with FEMU)."""
    if sequence is None:
        return None
    report("femu", 0.53, f"FEMU material updating on the {REFERENCE_TUBE} reference area")
    ref = next(t for t in sequence.tubes if t.flux.tube == REFERENCE_TUBE)
    return fit_reference_material(part, twin, poses, ref.flux, ref.nominal_m, seed=seed)
