"""The virtual inspection behind ``make demo``: plan the demo frame, simulate what the camera
would record on each tube, recover the wall thickness, and write pictures and JSON.

The thermal half is a closed loop on synthetic data: each Table 2 tube's nominal wall is
simulated with the 1-D finite-element model with nonlinear radiation (the paper's sequence: 40
cold frames, 5 s pulse, 20 s cooling, 40 Hz, 500 W), the lamp's non-uniform footprint scales
the rise across a 24 x 24 pixel patch (radiation is nearly linear at a ~14 K rise), 50 mK NETD
noise is added, and both thickness methods recover the wall. The model-based method inverts
the exact quadrupole model with linearised losses — a different model and discretisation from
the one that made the data, but the same laminate, so its figure measures noise and model-form
robustness, not material uncertainty; the blind-frequency method (the paper's) is model-free.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel
from planning.parts import bicycle_frame
from planning.pipeline import InspectionPlan, plan_inspection
from service.demo.figures import cell_figure, thermal_figure, trajectory_figure
from thermal.analysis import analyse
from thermal.boundary import Boundary
from thermal.excitation import Excitation
from thermal.fe1d import solve_fe1d
from thermal.laminate import paper_cfrp
from thermal.thermogram import Thermogram

__all__ = ["TABLE2_MM", "DemoResult", "run_demo", "simulate_tube_patch"]

Progress = Callable[[str, float, str], None]

# Table 2 of the paper (real / computed wall, mm; None where the paper gives no real value).
TABLE2_MM: dict[str, tuple[float | None, float]] = {
    "seat_tube": (2.64, 2.32),
    "head_tube": (4.05, 4.05),
    "down_tube": (2.05, 1.95),
    "top_tube": (None, 2.21),
    "seat_stay_left": (None, 3.61),  # the paper's "rear tube"
}
# The paper's measured sequence.
COLD_FRAMES, PULSE_S, COOLING_S, FRAME_RATE_HZ, POWER_W = 40, 5.0, 20.0, 40.0, 500.0
NETD_K = 0.05  # the camera's noise-equivalent temperature difference
PATCH_PX = 24
PIXEL_PITCH_ON_PART_M = 1.2e-3  # 17 um pitch x 0.85 m / 12 mm, rounded: ~1 mm per pixel


@dataclass(frozen=True)
class DemoResult:
    plan: InspectionPlan
    thickness_rows: tuple[dict[str, Any], ...]
    files: tuple[Path, ...]


def simulate_tube_patch(
    thickness_m: float, seed: int, excitation: Excitation | None = None
) -> Thermogram:
    """A (n_frames, 24, 24) thermogram in K of a uniform wall under the paper's sequence."""
    exc = excitation or Excitation(power_w=POWER_W, pulse_s=PULSE_S)
    n = COLD_FRAMES + round((PULSE_S + COOLING_S) * FRAME_RATE_HZ)
    times = np.arange(n) / FRAME_RATE_HZ
    t_pulse = COLD_FRAMES / FRAME_RATE_HZ
    boundary = Boundary()
    rise = np.zeros(n)
    hot = times > t_pulse
    fe = solve_fe1d(paper_cfrp(thickness_m), exc, boundary, times[hot] - t_pulse)
    rise[hot] = fe.front_rise_k
    # Footprint: the lamp's irradiance across the patch relative to its centre.
    half = (PATCH_PX - 1) / 2 * PIXEL_PITCH_ON_PART_M
    x = np.linspace(-half, half, PATCH_PX)
    xx, yy = np.meshgrid(x, x)
    scale = exc.footprint.per_watt(xx, yy) / exc.footprint.per_watt(np.zeros(1), np.zeros(1))
    frames = boundary.ambient_k + rise[:, None, None] * scale[None]
    frames = frames + np.random.default_rng(seed).normal(0.0, NETD_K, frames.shape)
    return Thermogram(
        frames=frames.astype(np.float32),
        times_s=times,
        pulse_start_s=t_pulse,
        pulse_s=PULSE_S,
        cold_frames=COLD_FRAMES,
        metadata={"source": "fe1d, nonlinear radiation", "thickness_m": thickness_m},
    )


def _thickness_study(part: Any, seed: int) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]]:
    rows, curves = [], {}
    for k, (label, (real, computed)) in enumerate(TABLE2_MM.items()):
        faces = part.face_labels == part.label_names.index(label)
        nominal = float(np.median(part.face_thickness_m[faces]))
        thermo = simulate_tube_patch(nominal, seed + k)
        curves[label] = thermo.frames[:, PATCH_PX // 2, PATCH_PX // 2] - thermo.frames[0].mean()
        row: dict[str, Any] = {
            "tube": label,
            "nominal_mm": nominal * 1e3,
            "paper_real_mm": real,
            "paper_computed_mm": computed,
        }
        for method in ("blind", "model"):
            # the blind method's C1 calibrated on the thermal model (the paper's 1.82 assumes
            # a flash; thermal.thickness.calibrate_c1)
            opts = AnalysisOptionsModel(
                method=method, cold_frames=COLD_FRAMES, calibrate_c1=method == "blind"
            )
            res = analyse(thermo, opts)
            vals = res.thickness.thickness_m[np.isfinite(res.thickness.thickness_m)]
            med = float(np.median(vals)) * 1e3 if vals.size else float("nan")
            row[f"{method}_mm"] = med
            row[f"{method}_error"] = med / (nominal * 1e3) - 1.0
        rows.append(row)
    return rows, curves


def run_demo(out_dir: Path, progress: Progress | None = None, seed: int = 0) -> DemoResult:
    """Plan and evaluate the virtual inspection of the demo frame; write results to ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda stage, fraction, message: None)
    report("part", 0.0, "building the procedural CFRP bicycle frame")
    part = bicycle_frame(seed=seed)
    plan = plan_inspection(part, progress=lambda s, f, m: report(s, 0.02 + 0.83 * f, m))
    report("thermal", 0.86, "simulating and analysing the Table 2 tubes")
    rows, curves = _thickness_study(part, seed)
    report("figures", 0.95, "writing pictures and JSON")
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
    plan.motion.write_csv(csv, dt=0.012)
    files += [plan_json, thick_json, csv]
    report("done", 1.0, f"wrote {len(files)} files to {out_dir}")
    return DemoResult(plan, tuple(rows), tuple(files))
