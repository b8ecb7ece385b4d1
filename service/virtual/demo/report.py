"""The demo's report folder: ``report.html``, GLBs with emissivity and thickness colours and
``summary.json``, from what the virtual inspection computed.

The thickness map puts each Table 2 tube's recovered wall (model-based method) on the faces of
that tube the plan sees; every other face has no measured value (grey). The FE snapshot is the
3-D layered model (thermal.fe3d) on a patch of the seat tube around its best-seen face, with
the lamp on the patch normal.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from planning.camera import Camera, Lamp
from planning.export import plan_camera_path, plan_glb, thickness_scale
from planning.parts import Delamination, Part
from planning.pipeline import InspectionPlan
from service.virtual.demo.femu_summary import femu_blocks
from service.virtual.report import (
    FigureBlock,
    Report,
    Section,
    TableBlock,
    TextBlock,
    comparison_table,
    write_report,
)
from service.virtual.report.figures_plan import (
    emissivity_map_figure,
    path_figure,
    pose_radiosity,
    pose_radiosity_figure,
)
from service.virtual.report.figures_thermal import (
    convergence_figure,
    fe_snapshot_figure,
    thickness_map_figure,
)
from service.virtual.report.setups import setups_section, setups_summary
from service.virtual.twin.inspect import VirtualInspection
from service.virtual.twin.scenario import DEMO_DEFECT_GAP
from service.virtual.verdict_report import verdict_blocks
from thermal.boundary import Boundary
from thermal.excitation import Excitation
from thermal.fe3d import Fe3dResult, patch_from_mesh, solve_fe3d
from thermal.laminate import paper_cfrp

__all__ = [
    "PAPER",
    "PNG_FILES",
    "face_thickness_map",
    "inspection_summary",
    "seat_tube_snapshot",
    "summary",
    "write_report_folder",
]

# The paper's figures beside ours (None: the paper gives none).
PAPER: dict[str, float | None] = {
    "mesh_faces": 28_623,
    "area_coverage": 0.85,
    "mean_emissivity": 0.82,
    "viewpoints": None,
    "cycle_time_s": None,
}
# File names of the report's own figures beside report.html.
PNG_FILES = {
    "path": "view_path.png",
    "fig8": "pose_radiosity.png",
    "fig9": "fe_snapshot.png",
    "thickness": "thickness_map.png",
    "convergence": "convergence.png",
}
SNAPSHOT_TUBE = "seat_tube"
SNAPSHOT_RADIUS_M = 0.025  # a 50 mm patch: the hot core of the lamp spot at the standoff


def face_thickness_map(
    part: Part, coverage_eps: np.ndarray, rows: Sequence[Mapping[str, Any]]
) -> np.ndarray:
    """(F,) m: each Table 2 tube's recovered wall on its seen faces, NaN elsewhere."""
    out = np.full(part.n_faces, np.nan)
    seen = np.asarray(coverage_eps) > 0
    for r in rows:
        faces = (part.face_labels == part.label_names.index(r["tube"])) & seen
        out[faces] = float(r["model_mm"]) * 1e-3
    return out


def seat_tube_snapshot(plan: InspectionPlan, nominal_m: float, quick: bool) -> Fe3dResult:
    """3-D FE response of a patch of the seat tube around its best-seen face (part frame)."""
    part = plan.cell.part
    eps = np.asarray(plan.coverage.face_best_emissivity)
    on_tube = np.flatnonzero(part.face_labels == part.label_names.index(SNAPSHOT_TUBE))
    # well seen and away from the tube's joints (where the extruded patch would fold): the
    # face nearest the tube's middle among those seen at >= 95 % of its best emissivity
    good = on_tube[eps[on_tube] >= 0.95 * eps[on_tube].max()]
    middle = part.mesh.triangles_center[on_tube].mean(axis=0)
    dist = np.linalg.norm(part.mesh.triangles_center[good] - middle, axis=1)
    centre = part.mesh.triangles_center[good[int(np.argmin(dist))]]
    patch = patch_from_mesh(part.mesh, centre, SNAPSHOT_RADIUS_M)
    # the paper's pulse; 4 Hz output in the quick run, 10 Hz otherwise (the FE steps itself)
    times = np.arange(0.0, 25.0, 0.25 if quick else 0.1)
    return solve_fe3d(
        paper_cfrp(nominal_m),
        Excitation(),
        Boundary(),
        times,
        patch,
        centre=centre,
    )


def summary(plan: InspectionPlan, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Every printed figure: coverage, views, cycle split, Table 2, the paper's values."""
    cov, mot = plan.coverage, plan.motion
    table2 = [
        {
            "tube": r["tube"],
            "nominal_mm": r["nominal_mm"],
            "computed_mm": r["model_mm"],
            "error_mm": r["model_mm"] - r["nominal_mm"],
            "blind_mm": r["blind_mm"],
            "blind_error_mm": None if r["blind_mm"] is None else r["blind_mm"] - r["nominal_mm"],
            "paper_real_mm": r["paper_real_mm"],
            "paper_computed_mm": r["paper_computed_mm"],
        }
        for r in rows
    ]
    return {
        "part": plan.part_name,
        "mesh_faces": plan.cell.part.n_faces,
        "area_coverage": cov.area_coverage,
        "mean_emissivity": cov.mean_emissivity,
        "viewpoints": len(cov.viewpoints),
        "viewpoints_lower_bound": cov.lower_bound,
        "setups": setups_summary(cov),
        "viewpoints_visited": len(mot.order),
        "cycle_time_s": mot.cycle_time_s,
        "motion_time_s": mot.motion_time_s,
        "dwell_time_s": mot.dwell_time_s,
        "planning_wall_time_s": plan.wall_time_s.get("total"),
        "table2": table2,
        "paper": PAPER,
    }


def _table2_block(table2: Sequence[Mapping[str, Any]]) -> TableBlock:
    rows = tuple(
        (
            t["tube"],
            t["nominal_mm"],
            t["computed_mm"],
            t["error_mm"],
            t["blind_mm"],
            t["paper_real_mm"],
            t["paper_computed_mm"],
            None if t["paper_real_mm"] is None else t["paper_computed_mm"] - t["paper_real_mm"],
        )
        for t in table2
    )
    return TableBlock(
        (
            "tube",
            "nominal (mm)",
            "computed (mm)",
            "error (mm)",
            "blind freq. (mm)",
            "paper real (mm)",
            "paper computed (mm)",
            "paper error (mm)",
        ),
        rows,
        caption="Table 2: real against computed wall thickness (computed: model-based inversion)",
        float_format="{:.2f}",
    )


def _baseline_block(s: Mapping[str, Any]) -> tuple[TableBlock, ...]:
    """Ours beside the plain greedy + nearest-neighbour plan (summary.json's ``baseline``)."""
    b = s.get("baseline")
    if b is None:
        return ()
    rows = tuple(
        (label, s[key], b[key])
        for label, key in (
            ("views", "viewpoints"),
            ("area coverage (%)", "area_coverage"),
            ("mean emissivity (seen area)", "mean_emissivity"),
            ("cycle: motion (s)", "motion_time_s"),
            ("cycle time (s)", "cycle_time_s"),
        )
    )
    rows = tuple(
        (label, 100 * o, 100 * g) if label.endswith("(%)") else (label, o, g)
        for label, o, g in rows
    )
    return (
        TableBlock(
            ("figure", "thermoplan", "plain greedy + nearest neighbour"),
            rows,
            caption="Ours against the plain greedy selection (no set-cover improvement) "
            "visited in nearest-neighbour order (no 2-opt/Or-opt, no pose refinement), "
            "on the same candidates",
            float_format="{:.4g}",
        ),
    )


def _report(s: Mapping[str, Any], pngs: Mapping[str, bytes], notes: str) -> Report:
    def pct(v: float | None) -> str | None:
        return None if v is None else f"{v:.1%}"

    overview = comparison_table(
        [
            ("mesh faces", PAPER["mesh_faces"], s["mesh_faces"]),
            ("area coverage", pct(PAPER["area_coverage"]), pct(s["area_coverage"])),
            ("mean emissivity (seen area)", PAPER["mean_emissivity"], s["mean_emissivity"]),
            ("views", PAPER["viewpoints"], s["viewpoints"]),
            ("views, LP lower bound", None, s["viewpoints_lower_bound"]),
            ("cycle time (s)", PAPER["cycle_time_s"], s["cycle_time_s"]),
            ("cycle: motion (s)", None, s["motion_time_s"]),
            ("cycle: dwell at the views (s)", None, s["dwell_time_s"]),
        ],
        caption="The paper's figures beside ours",
    )
    baseline = _baseline_block(s)
    captions = {
        "fig7": "Emissivity coverage map on the frame (cf. the paper's Fig. 7): best directional "
        "emissivity per face over the selected views; red faces are seen by no view.",
        "path": "The camera path through the views in visiting order (orange: the camera centre "
        "along the collision-free trajectory).",
        "fig8": "One pose's field of view (cf. Fig. 8): directional emissivity and the expected "
        "radiosity, emissivity x lamp irradiance, over the faces seen from it.",
        "fig9": "Thermal FE snapshot (cf. Fig. 9): 3-D layered model of a seat-tube patch under "
        "the 5 s, 500 W pulse, front-face rise at the end of the pulse.",
        "thickness": "Wall thickness map (cf. Figs. 6 and 10): each Table 2 tube's recovered "
        "wall on its seen faces; grey: not measured; red: the outline of a found defect.",
        "convergence": "Convergence of the optimiser (FEMU: one excitation design per Table 2 "
        "tube, objective = thickness error + constraint and time terms, m): objective per FE "
        "call and the best so far.",
        "trajectory": "Joint angles and speeds at the 12 ms RSI cycle.",
        "thermal": "Simulated thermograms (tube centre pixel) and the recovered walls.",
    }
    figures = tuple(FigureBlock(pngs[k], captions[k]) for k in captions if k in pngs)
    return Report(
        title="Virtual inspection of the demo CFRP bicycle frame",
        subtitle=f"KUKA KR 16-2, {s['viewpoints']} views, area coverage "
        f"{s['area_coverage']:.1%}, mean emissivity {s['mean_emissivity']:.3f}",
        sections=(
            *((Section("Verdict", verdict_blocks(s["verdict"])),) if "verdict" in s else ()),
            Section("Summary", (overview, *baseline)),
            *filter(None, (setups_section(s.get("setups", ())),)),
            Section("Wall thickness", (_table2_block(s["table2"]),)),
            *(
                (Section("Excitation design and material updating (FEMU)", femu_blocks(s["femu"])),)
                if "femu" in s
                else ()
            ),
            Section("Figures", figures),
            Section("Method notes", (TextBlock(notes),)),
        ),
        footer="Written by thermoplan demo; every figure is also in summary.json.",
    )


def write_report_folder(
    out_dir: Path,
    plan: InspectionPlan,
    rows: Sequence[Mapping[str, Any]],
    extra_pngs: Mapping[str, bytes],
    notes: str,
    quick: bool = False,
    *,
    defect_faces: np.ndarray | None = None,
    convergence: Sequence[tuple[int, float]]
    | Mapping[str, Sequence[tuple[int, float]]]
    | None = None,
    extra_summary: Mapping[str, Any] | None = None,
    face_thickness_m: np.ndarray | None = None,
) -> list[Path]:
    """Write the figures (PNG), the GLBs, summary.json and report.html into ``out_dir``.

    ``defect_faces`` (F,) bool outlines a found defect on the thickness map; ``convergence``
    (call, objective) pairs of an optimiser (e.g. FEMU) add its convergence figure;
    ``extra_summary`` is merged into summary.json (e.g. ``defect_found``); ``face_thickness_m``
    (F,) m is the mapped wall to show (default: each Table 2 tube's row). ``extra_pngs`` adds
    figures by key (``"trajectory"``, ``"thermal"``; ``"fig7"`` replaces the emissivity map).
    """
    part, cov, cell = plan.cell.part, plan.coverage, plan.cell
    thick = (
        face_thickness_map(part, cov.face_best_emissivity, rows)
        if face_thickness_m is None
        else np.asarray(face_thickness_m, dtype=float)
    )
    first = cov.viewpoints[plan.motion.order[0] if plan.motion.order else 0]
    pr = pose_radiosity(cell.world_mesh_of_part(), first.pose, Camera(), Lamp())
    snap_nominal = next(r["nominal_mm"] for r in rows if r["tube"] == SNAPSHOT_TUBE) * 1e-3
    snap = seat_tube_snapshot(plan, snap_nominal, quick)
    pngs = {
        "path": path_figure(cell, cov, plan.motion, plan_camera_path(plan)),
        "fig8": pose_radiosity_figure(pr, title="the first view in visiting order"),
        "fig9": fe_snapshot_figure(
            snap, 5.0, title=f"{SNAPSHOT_TUBE}, {snap_nominal * 1e3:.2f} mm wall"
        ),
        "thickness": thickness_map_figure(
            cell.world_mesh_of_part(),
            thick,
            defect_faces,
            title="recovered wall thickness (model-based)",
        ),
        **extra_pngs,
    }
    if "fig7" not in pngs:
        pngs["fig7"] = emissivity_map_figure(cell, cov)
    if convergence:
        label = "objective" if not isinstance(convergence, Mapping) else "FEMU objective (m)"
        pngs["convergence"] = convergence_figure(convergence, label)
    files: list[Path] = []
    # Fig. 7 is the demo's cell_emission_map.png already
    for key, name in PNG_FILES.items():
        if key in pngs:
            (out_dir / name).write_bytes(pngs[key])
            files.append(out_dir / name)
    files += _write_glbs(out_dir, plan, thick)
    s = {**summary(plan, rows), **(extra_summary or {})}
    (out_dir / "summary.json").write_text(json.dumps(s, indent=2))
    files.append(out_dir / "summary.json")
    files.append(write_report(_report(s, pngs, notes), out_dir / "report.html"))
    return files


def _write_glbs(out_dir: Path, plan: InspectionPlan, thick: np.ndarray) -> list[Path]:
    """The emissivity, mapped-thickness and nominal-thickness GLBs (one colour scale)."""
    nominal = np.asarray(plan.cell.part.face_thickness_m, dtype=float)
    scale = thickness_scale(np.concatenate([nominal, thick]))  # one scale: comparable colours
    glbs = {
        "part_emissivity.glb": plan_glb(plan, "emissivity"),
        "part_thickness.glb": plan_glb(plan, "thickness", face_values=thick, scale=scale),
        "part_nominal_thickness.glb": plan_glb(plan, "thickness", scale=scale),
    }
    files = []
    for name, data in glbs.items():
        (out_dir / name).write_bytes(data)
        files.append(out_dir / name)
    return files


def inspection_summary(vi: VirtualInspection, defect: Delamination | None) -> dict[str, Any]:
    """summary.json's twin-inspection figures: the mapped Table 2 walls, the hidden defect's
    score, the measured share and the mapping uncertainty."""
    d = vi.defect
    return {
        # summary.json's "table2" is the report's (its computed_mm is this mapped wall)
        "table2_locations": [
            {
                "tube": r.location.tube,
                "where": r.location.where,
                "nominal_mm": r.nominal_mm,
                "computed_mm": r.computed_mm,
                "error_mm": r.error_mm,
                "paper_real_mm": r.location.paper_real_mm,
                "paper_computed_mm": r.location.paper_computed_mm,
                "mapped_faces": r.mapped_faces,
            }
            for r in vi.table2
        ],
        "defect": None
        if defect is None
        else {
            "tube": defect.label,
            "radius_mm": defect.radius_m * 1e3,
            "depth_mm": defect.depth_m * 1e3,
            # how the twin made it: an air gap in its own 3-D FE patch (heat flows round it)
            "simulated": "3-D FE patch, air gap",
            "gap_um": DEMO_DEFECT_GAP.thickness_m * 1e6,
        },
        "defect_found": bool(d is not None and d.found),
        "defect_position_error_mm": None
        if d is None or d.position_error_m is None
        else d.position_error_m * 1e3,
        "defect_size_error": None if d is None else d.size_error,
        "defect_depth_error": None if d is None else d.depth_error,
        "defect_iou": None if d is None else d.iou,
        # the frame-wide call (service.virtual.twin.inspect): every flagged face, and those off the defect
        "defect_called_area_mm2": None if d is None else d.called_area_m2 * 1e6,
        "defect_false_call_area_mm2": None if d is None else d.false_call_area_m2 * 1e6,
        "defect_depth_found_mm": None
        if d is None or d.depth_found_m is None
        else d.depth_found_m * 1e3,
        # the wall rule's calls (below 75 % of nominal), no longer the defect call: on the
        # quick demo it calls sound walls (service.virtual.twin.inspect)
        "wall_rule_call_faces": None
        if vi.face_wall_call is None
        else int(np.count_nonzero(vi.face_wall_call)),
        "measured_face_fraction": float(np.isfinite(vi.face_thickness_m).mean()),
        # how far a mapped value may have come from (the cell's calibration residuals, or the
        # stated default when none was measured) and the thickness spread that causes
        "mapping_uncertainty": vi.mapping_uncertainty.summary(),
        "twin_wall_time_s": vi.wall_time_s,
    }
