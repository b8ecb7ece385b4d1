"""Parts: demo-frame build time and element count; STL load + validation overhead; a CAD
(STEP) wing loaded through OpenCASCADE against an independent mesh of the same B-rep.

The STEP wing is a NACA 0012 section (250 mm chord) lofted over 600 mm by gmsh's
OpenCASCADE kernel (``tests/planning/foreign_parts.py``); gmsh's own surface mesher gives the
independent STL of the same B-rep. The issue's target: the STEP loads in <= 10 s and plans
like the STL (coverage within 1 %).

Third-party parts planned end to end (``parts_rows``): the issue's NACA 0005 wing (1 m span,
250 mm chord) and a 600 x 400 mm open skin panel (3 mm stated wall), both given in mm, from
``tests/planning/foreign_parts.py``; ``--setups auto`` coverage, then the motion of every
setup, with our order's real motion against nearest neighbour's on the same views (both
planned and timed by the same motion stage).
"""

from __future__ import annotations

import functools
import io
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import trimesh

from api_schemas.coverage import CoverageOptionsModel
from bench.timing_utils import median_time
from planning.camera import Camera
from planning.cell import build_cell
from planning.coverage import plan_coverage
from planning.coverage.setups import plan_setups
from planning.motion import plan_motion
from planning.parts import Part, bicycle_frame, load_part
from planning.parts.bicycle import _build
from planning.robot import load_robot
from tests.planning.foreign_parts import naca_wing_mm, skin_panel_mm, write_naca_wing_step

PAPER_ELEMENTS = 28_623  # the paper's frame mesh


def _uncached_frame(h: float) -> None:
    _build.cache_clear()
    bicycle_frame(element_size_m=h)


def _gmsh_stl(step: Path, stl: Path, size_mm: float) -> None:
    import gmsh  # dev dependency: the independent mesher

    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.importShapes(str(step))
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", size_mm)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(stl))
    finally:
        gmsh.finalize()


def step_rows() -> list[str]:
    """STEP load time and coverage against gmsh's STL of the same B-rep."""
    with tempfile.TemporaryDirectory() as tmp:
        step, stl = Path(tmp) / "wing.step", Path(tmp) / "wing.stl"
        write_naca_wing_step(str(step))
        _gmsh_stl(step, stl, 8.0)
        t_cpu = time.process_time()
        t_step = median_time(lambda: load_part(step, "mm"), repeats=3)
        cpu = (time.process_time() - t_cpu) / 3
        cad = load_part(step, "mm")
        ref = load_part(stl, "mm", max_edge_m=0.01)
    robot = load_robot("kr16_2")
    cov = [
        plan_coverage(p, build_cell(robot, p), options=CoverageOptionsModel()).area_coverage
        for p in (cad, ref)
    ]
    return [
        f"| STEP wing load (OpenCASCADE, 0.1 mm chordal, 10 mm edges; median of 3) | "
        f"{cad.n_faces} | {t_step:.2f} s wall, {cpu:.2f} s CPU | target 10 s: "
        f"{t_step / 10:.2f} |",
        f"| STEP wing area / gmsh STL area | {cad.area:.5f} m2 | {ref.area:.5f} m2 | "
        f"{cad.area / ref.area:.4f} |",
        f"| STEP wing coverage / gmsh STL coverage (default options) | {cov[0]:.4f} | "
        f"{cov[1]:.4f} | {cov[0] / cov[1]:.4f} |",
    ]


@dataclass(frozen=True)
class _Views:
    viewpoints: tuple


def _part_row(name: str, part: Part) -> str:
    """Setups auto + motion per setup: the issue's figures for one part."""
    cell = build_cell(load_robot("kr16_2"), part)
    t0 = time.perf_counter()
    res = plan_setups(part, cell, Camera(), CoverageOptionsModel(), "auto")
    t_cov = time.perf_counter() - t0
    skipped, ours, nn, est, t_mot = 0, 0.0, 0.0, 0.0, 0.0
    for st in res.setups:
        views = _Views(tuple(res.viewpoints[i] for i in st.viewpoint_indices))
        t0 = time.perf_counter()
        m = plan_motion(views, cell.with_part_pose(st.part_pose))
        t_mot += time.perf_counter() - t0
        skipped += len(m.failures)
        ours, est = ours + m.motion_time_s, est + m.stats["planned_estimate_s"]
        nn += m.stats["nearest_neighbour_motion_s"]
    k = len(res.setups)
    return (
        f"| {name} | {k} | {len(res.viewpoints)} | {res.area_coverage:.3f} | "
        f"{res.mean_emissivity:.4f} | {skipped} | {t_cov / k:.1f} | {t_mot / k:.1f} | "
        f"{(t_cov + t_mot) / k / 180:.2f} | {ours:.2f} / {nn:.2f} = {ours / nn:.3f} | "
        f"{ours / est:.3f} |"
    )


def _stl(mesh: trimesh.Trimesh) -> bytes:
    return bytes(mesh.export(file_type="stl"))  # type: ignore[arg-type]


def parts_rows() -> list[str]:
    wing = naca_wing_mm(chord_mm=250.0, span_mm=1000.0, t=0.05)
    skin = skin_panel_mm(width_mm=600.0, length_mm=400.0)
    rows = [
        _part_row(
            "NACA 0005 wing, 1 m span",
            load_part(_stl(wing), "mm", file_type="stl"),
        ),
        _part_row(
            "skin panel 0.6 m, 3 mm wall",
            load_part(_stl(skin), "mm", file_type="stl", shell_thickness_m=0.003),
        ),
    ]
    return [
        "| part (given in mm) | setups | views | union coverage | mean emissivity | skipped by "
        "motion | coverage s / setup | motion s / setup | (coverage + motion) / setup / 180 s "
        "| real motion ours / NN (s) | ours real / estimate |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Load average after the parts: {os.getloadavg()[0]:.1f} (2 cores); times are wall.",
    ]


def run() -> str:
    rows = []
    for h in (0.005, 0.004, 0.003):
        t = median_time(functools.partial(_uncached_frame, h), repeats=5)
        t0 = time.perf_counter()
        part = bicycle_frame(element_size_m=h)
        cached = time.perf_counter() - t0
        rows.append(
            f"| bicycle_frame h={h * 1e3:.0f} mm | {part.n_faces} | "
            f"{part.n_faces / PAPER_ELEMENTS:.3f} | {t * 1e3:.0f} ms | {cached * 1e3:.1f} ms | "
            f"{part.mesh.is_watertight} |"
        )
    big = bicycle_frame(element_size_m=0.0026)
    data = bytes(big.mesh.export(file_type="stl"))  # type: ignore[arg-type]
    t_raw = median_time(
        lambda: trimesh.load(io.BytesIO(data), file_type="stl", force="mesh"), repeats=5
    )
    t_ours = median_time(lambda: load_part(data, "m"), repeats=5)
    n = len(big.mesh.faces)
    lines = [
        "## Parts",
        "",
        f"Element count against the paper's {PAPER_ELEMENTS:,}-element frame mesh; build time "
        "uncached (manifold3d union of 9 meshed tubes + labelling), repeat calls are cached.",
        "",
        "| item | faces | faces / paper | build (median of 5) | cached call | watertight |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        f"Loading a {n:,}-face binary STL ({len(data) / 1e6:.1f} MB) from bytes:",
        "",
        "| loader | time (median of 5) | ratio vs raw trimesh.load |",
        "|---|---|---|",
        f"| trimesh.load (process=True) | {t_raw * 1e3:.0f} ms | 1.00 |",
        "| load_part (parse + validate + merge + orient, units m) | "
        f"{t_ours * 1e3:.0f} ms | {t_ours / t_raw:.2f} |",
        "",
        "A CAD part (STEP) against an independent mesh of the same B-rep:",
        "",
        "| item | value | reference | ratio |",
        "|---|---|---|---|",
        *step_rows(),
        "",
        "Third-party parts, setups auto, motion per setup (targets: union >= 0.90 with <= 2 "
        "setups, mean >= 0.80, 0 skipped, <= 180 s per setup):",
        "",
        *parts_rows(),
    ]
    return "\n".join(lines) + "\n"
