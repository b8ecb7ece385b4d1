"""``thermoplan demo --quick``'s report folder: report.html with real pictures, GLBs with
emissivity and thickness colours, summary.json with the figures the issue asks for."""

from __future__ import annotations

import base64
import io
import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from api_schemas.verdict import AcceptanceCriteriaModel, LimitsModel
from planning.camera import Camera
from service.virtual.demo import TABLE2_MM, DemoResult
from service.virtual.demo.report import PNG_FILES, write_report_folder
from service.virtual.demo.virtual import twin_options, view_analysis
from service.virtual.twin import DigitalTwin
from service.virtual.twin.inspect import VirtualInspection, inspect_virtually
from service.virtual.twin.scenario import delamination_patch, demo_defect
from service.virtual.verdict import evaluate


@pytest.fixture(scope="module")
def quick_run(quick_demo_run: tuple[Path, DemoResult]) -> tuple[Path, DemoResult]:
    """The session's one quick demo (tests/conftest.py), shared with other modules: read it."""
    return quick_demo_run


@pytest.fixture(scope="module")
def quick_demo(quick_run: tuple[Path, DemoResult]) -> Path:
    return quick_run[0]


@pytest.mark.slow
def test_report_images_exist_and_are_not_blank(quick_demo: Path) -> None:
    doc = (quick_demo / "report.html").read_text()
    images = re.findall(r'<img src="data:image/png;base64,([^"]+)"', doc)
    # Fig. 7, path, Fig. 8, Fig. 9, thickness, FEMU convergence, trajectory, thermograms
    assert len(images) == 8
    for data in images:
        px = np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("L"), dtype=float)
        assert px.shape[0] > 300 and px.std() > 10.0
    assert re.findall(r'src="(?!data:)', doc) == [] and "<link" not in doc and "<script" not in doc
    for name in (*PNG_FILES.values(), "cell_emission_map.png", "thickness.png"):
        assert (quick_demo / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_summary_holds_the_figures(quick_demo: Path) -> None:
    s = json.loads((quick_demo / "summary.json").read_text())
    plan = json.loads((quick_demo / "inspection_plan.json").read_text())
    assert s["area_coverage"] == pytest.approx(plan["coverage"]["area_coverage"])
    assert s["mean_emissivity"] == pytest.approx(plan["coverage"]["mean_emissivity"])
    assert s["viewpoints"] == len(plan["coverage"]["viewpoints"])
    assert s["cycle_time_s"] == pytest.approx(plan["motion"]["cycle_time_s"])
    assert s["cycle_time_s"] == pytest.approx(s["motion_time_s"] + s["dwell_time_s"])
    assert [t["tube"] for t in s["table2"]] == list(TABLE2_MM)
    for t in s["table2"]:
        assert set(t) >= {"tube", "nominal_mm", "computed_mm", "error_mm"}
        assert t["error_mm"] == pytest.approx(t["computed_mm"] - t["nominal_mm"])
        assert abs(t["error_mm"]) < 0.03 * t["nominal_mm"]  # model-based inversion, 50 mK NETD
    doc = (quick_demo / "report.html").read_text()
    assert f"<td>{s['table2'][0]['nominal_mm']:.2f}</td>" in doc


@pytest.mark.slow
def test_the_plain_greedy_nearest_neighbour_baseline_is_never_better(
    quick_run: tuple[Path, DemoResult],
) -> None:
    out, result = quick_run
    s = json.loads((out / "summary.json").read_text())
    b = s["baseline"]
    assert result.baseline is not None and b["viewpoints"] == result.baseline.viewpoints
    # the same candidates and targets: the baseline needs at least as many views (so as
    # much dwell) and as long an estimated joint travel (the sequencing model both tours are
    # chosen in; the planned legs around obstacles can differ from it either way), and its
    # own figures add up
    assert s["viewpoints"] <= b["viewpoints"]
    assert s["dwell_time_s"] <= b["dwell_time_s"] + 1e-9
    assert result.plan.motion.sequence_cost_s <= result.baseline.motion.sequence_cost_s + 1e-9
    assert b["cycle_time_s"] == pytest.approx(b["motion_time_s"] + b["dwell_time_s"])
    assert b["viewpoints_visited"] == len(result.baseline.motion.order)
    # both meet the targets the selection was held to (the same definitions of the figures)
    st = result.plan.coverage.stats
    assert b["area_coverage"] >= st.target_coverage_effective - 1e-9
    assert b["mean_emissivity"] >= st.target_mean_emissivity_effective - 1e-9
    doc = (out / "report.html").read_text()
    assert "plain greedy + nearest neighbour" in doc
    assert f"<td>{b['viewpoints']}</td>" in doc


@pytest.mark.slow
def test_the_quick_demo_executes_inspects_and_reads_the_table2_walls(
    quick_run: tuple[Path, DemoResult],
) -> None:
    out, result = quick_run
    s = json.loads((out / "summary.json").read_text())
    # the quick plan's few views still see most of the frame well
    assert s["area_coverage"] > 0.5 and s["mean_emissivity"] > 0.78
    # executed over RSI on the simulator process: every view, on its joints, few late answers
    e = s["execution"]
    assert e["completed"] and e["max_viewpoint_error_deg"] < 0.01
    assert result.execution is not None and len(result.execution.poses) == s["viewpoints_visited"]
    # the twin's records, analysed and mapped, give the Table 2 walls within 0.1 mm; the thick
    # walls (3.61, 4.05 mm: diffusion times beyond the designed 16 s record, held to 0.1 mm on
    # the nominal model only) may instead be unresolved, never a wrong number
    for t in s["table2_locations"]:
        if t["computed_mm"] is None:
            assert t["nominal_mm"] > 3.0, t
        else:
            assert abs(t["error_mm"]) < 0.1, t
    assert sum(t["computed_mm"] is not None for t in s["table2_locations"]) >= 3


@pytest.mark.slow
def test_the_quick_demo_finds_the_hidden_defect(quick_run: tuple[Path, DemoResult]) -> None:
    out, _ = quick_run
    s = json.loads((out / "summary.json").read_text())
    # the hidden delamination is found where it is (within its diameter at the quick
    # demo's 8 x 8 binning, ~5.6 mm pixels), at about its depth
    assert s["defect_found"]
    assert s["defect_position_error_mm"] < 2.0 * s["defect"]["radius_mm"]
    assert abs(s["defect_depth_error"]) < 0.2


# Screening criteria a request for the quick plan states (api_schemas.verdict: the limits are
# the request's): its 12 views see a fifth of the frame (coverage 0.20 on seed 0), so the
# coverage it asks for is 0.15, and its short designed record reads sound walls as low as
# 0.78 of nominal at the 2 % tail (the walls scatter ~2.8x wider than the analysis states:
# service.virtual.twin.inspect), so it holds the walls to the defect fraction of the wall rule
# (0.75) instead of 0.85. The defect limits stay the defaults. The full-fidelity defaults are
# untouched; the verdict states the seen share it rests on.
QUICK_SCREENING = AcceptanceCriteriaModel(
    part=LimitsModel(min_coverage=0.15, min_wall_fraction=0.75)
)


def _verdict(result: DemoResult, vi: VirtualInspection, criteria: AcceptanceCriteriaModel):  # type: ignore[no-untyped-def]
    return evaluate(vi.inspection_map(result.plan.cell.part), criteria)


@pytest.mark.slow
def test_the_verdict_rejects_the_delaminated_frame_naming_the_region(
    quick_run: tuple[Path, DemoResult],
) -> None:
    out, result = quick_run
    assert result.verdict is not None and result.inspection is not None
    part = result.plan.cell.part
    hidden = demo_defect(part)
    for v in (result.verdict, _verdict(result, result.inspection, QUICK_SCREENING)):
        assert v.verdict == "rejected"
        # rejected for the delamination alone, named on the down tube, where it is
        rejecting = {
            c.criterion for c in v.criteria if c.outcome == "fail" and c.effect == "reject"
        }
        assert rejecting == {"max_defect_area_m2"}, v.criteria
        (region,) = [r for r in v.failed_regions if r.criterion == "max_defect_area_m2"]
        assert region.region == hidden.label == "down_tube"
        error = np.linalg.norm(np.asarray(region.centroid_m) - np.asarray(hidden.centre_m))
        assert error < 2.0 * hidden.radius_m, error
    s = json.loads((out / "summary.json").read_text())
    assert s["verdict"]["verdict"] == "rejected"
    assert "Judged on the" in (out / "report.html").read_text()


@pytest.mark.slow  # the twin of the sound frame records and analyses the 12 views: ~20 s
def test_the_same_frame_without_the_delamination_raises_no_call_and_is_accepted(
    quick_run: tuple[Path, DemoResult],
) -> None:
    """The quick demo's frame, plan, poses, designed sequence and fitted laminate, with the
    delamination's 3-D patch solved on the sound wall: nothing is called, and the screening
    criteria accept it on the share the views saw (the same criteria reject the frame with
    the delamination)."""
    _, result = quick_run
    assert result.execution is not None and result.inspection is not None
    plan, part = result.plan, result.plan.cell.part
    patch = replace(delamination_patch(part, plan.cell, demo_defect(part)), defect_faces=())
    twin = DigitalTwin(part, plan.cell, Camera(), twin_options(True, result.sequence),
                       fe3d_patches=[patch])  # fmt: skip
    analysis = view_analysis(twin, result.material, result.sequence)
    vi = inspect_virtually(part, twin, list(result.execution.poses), analysis)
    assert vi.face_delamination is not None and not vi.face_defect.any()
    v = _verdict(result, vi, QUICK_SCREENING)
    assert v.verdict == "accepted", v.criteria
    seen = next(c for c in v.criteria if c.criterion == "min_coverage")
    assert seen.measured is not None and 0.15 <= seen.measured < 0.5  # a fifth was judged
    # under the full defaults it needs review (too little seen), it is never accepted
    assert _verdict(result, vi, AcceptanceCriteriaModel()).verdict == "needs_review"


@pytest.mark.slow
def test_glbs_carry_emissivity_and_thickness_colours(quick_demo: Path) -> None:
    plan = json.loads((quick_demo / "inspection_plan.json").read_text())
    for name, quantity in (
        ("part_emissivity.glb", "best directional emissivity"),
        ("part_thickness.glb", "wall thickness"),
        ("part_nominal_thickness.glb", "wall thickness"),
    ):
        scene = trimesh.load(quick_demo / name, file_type="glb", process=False)
        assert isinstance(scene, trimesh.Scene)
        legend = scene.metadata["thermoplan"]
        assert legend["quantity"] == quantity
        assert legend["viewpoints"] == len(plan["coverage"]["viewpoints"])
        part = scene.geometry["part"]
        colours = np.asarray(part.visual.vertex_colors)[:, :3]
        assert len(np.unique(colours, axis=0)) > 3, f"{name}: too few colours"
    s = json.loads((quick_demo / "summary.json").read_text())
    measured = trimesh.load(quick_demo / "part_thickness.glb", file_type="glb", process=False)
    legend = measured.metadata["thermoplan"]
    assert legend["unit"] == "mm"
    computed = [t["computed_mm"] for t in s["table2"]]
    assert legend["vmin"] <= min(computed) and max(computed) <= legend["vmax"]
    assert 0 < legend["faces_with_value"] < legend["faces"]  # only the Table 2 tubes measured


@pytest.mark.slow
def test_defect_outline_convergence_and_extra_figures(
    quick_run: tuple[Path, DemoResult], tmp_path: Path
) -> None:
    """What the integrator adds (a found defect, FEMU's history) lands in the report."""
    _, result = quick_run
    part = result.plan.cell.part
    tube = part.face_labels == part.label_names.index("down_tube")
    c = part.mesh.triangles_center
    on = np.flatnonzero(tube)
    centre = c[on[np.argmin(np.linalg.norm(c[on] - c[on].mean(axis=0), axis=1))]]
    defect = tube & (np.linalg.norm(c - centre, axis=1) < 0.03)
    assert defect.sum() > 20
    history = [(k, 1.0 / k) for k in range(1, 20)]
    files = write_report_folder(
        tmp_path,
        result.plan,
        result.thickness_rows,
        {},
        "notes",
        quick=True,
        defect_faces=defect,
        convergence=history,
        extra_summary={"defect_found": True},
    )
    assert tmp_path / "convergence.png" in files
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["defect_found"] is True and "area_coverage" in s
    doc = (tmp_path / "report.html").read_text()
    assert len(re.findall(r'<img src="data:image/png;base64,', doc)) == 6
    px = np.asarray(Image.open(tmp_path / "thickness_map.png").convert("RGB"), dtype=int)
    red = (px[..., 0] > 200) & (px[..., 1] < 70) & (px[..., 2] < 70)
    assert red.sum() > 20, "the defect outline must show on the thickness map"


@pytest.mark.slow
def test_the_quick_demo_records_the_femu_design_and_the_fitted_material(
    quick_run: tuple[Path, DemoResult],
) -> None:
    """FEMU is on by default: a designed excitation inside Table 1, dwelt at every view, and
    the laminate fitted on the reference area close to the twin's own."""
    out, result = quick_run
    s = json.loads((out / "summary.json").read_text())
    f = s["femu"]
    d = f["designed"]
    assert 100 <= d["power_w"] <= 500 and 2 <= d["pulse_s"] <= 20 and 5 <= d["frame_rate_hz"] <= 50
    assert [t["tube"] for t in f["tubes"]] == list(TABLE2_MM)
    for t in f["tubes"]:  # each tube's optimum inside Table 1, lit by the twin's lamp
        o = t["optimum"]
        assert 100 <= o["power_w"] <= 500 and 2 <= o["pulse_s"] <= 20
        assert 5 <= o["frame_rate_hz"] <= 50 and t["absorbed_flux_w_m2"] > 0
    # the design was checked on mismatched forward models, >= 20 draws, and the figures say
    # whether it passed: robust p95 of the thin walls, nominal p95 of the thick, delamination
    # pass rate; a passing design meets the thresholds it claims
    r = d["robustness"]
    assert r["draws"] >= 20 and r["from"] == d["from"]
    assert set(r["walls_under_mismatch"]) == {
        t["tube"] for t in f["tubes"] if t["nominal_mm"] <= 3.0
    }
    assert len(r["delamination_pass_rate"]) == 2
    if d["within_tolerance"]:
        assert all(v is not None and v < 0.1 for v in r["wall_p95_mm"].values()), r
        assert min(r["delamination_pass_rate"].values()) >= 0.9, r
    else:  # nothing passed: every check says so
        assert not any(c["passes"] for c in f["checks"])
    assert f["checks"][-1]["from"] == d["from"] or not d["within_tolerance"]
    assert f["paper_dwell_time_s"] == pytest.approx(26.0 * s["viewpoints_visited"])
    # the robot dwells the designed sequence at every view, and the twin records it
    seq = result.sequence
    assert seq is not None and f["time_per_view_s"] == pytest.approx(seq.time_per_view_s)
    assert s["dwell_time_s"] == pytest.approx(s["viewpoints_visited"] * seq.time_per_view_s)
    assert s["cycle_time_s"] == pytest.approx(f["cycle_time_s"])
    assert f["paper_time_per_view_s"] == 26.0
    assert f["paper_cycle_time_s"] == pytest.approx(
        s["motion_time_s"] + s["viewpoints_visited"] * 26.0, rel=1e-6
    )
    # material updating: the plies' diffusivity within 5 % of the twin's (a 78-pixel reference
    # of the quick twin's coarse record), the absorbed fraction within 5 %
    m = f["material"]
    assert abs(m["relative_error"]["diffusivity_m2s"]) < 0.05, m
    assert abs(m["relative_error"]["absorbed_fraction"]) < 0.05, m
    assert m["rms_misfit_k"] < 0.02  # the noise floor: 50 mK over the reference's pixels
    doc = (out / "report.html").read_text()
    assert "paper&#x27;s protocol" in doc or "paper's protocol" in doc
