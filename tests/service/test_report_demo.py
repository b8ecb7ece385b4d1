"""``thermoplan demo --quick``'s report folder: report.html with real pictures, GLBs with
emissivity and thickness colours, summary.json with the figures the issue asks for."""

from __future__ import annotations

import base64
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from service.demo import TABLE2_MM, run_demo
from service.demo.report import PNG_FILES


@pytest.fixture(scope="module")
def quick_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo")
    run_demo(out, quick=True)
    return out


@pytest.mark.slow
def test_report_images_exist_and_are_not_blank(quick_demo: Path) -> None:
    doc = (quick_demo / "report.html").read_text()
    images = re.findall(r'<img src="data:image/png;base64,([^"]+)"', doc)
    assert len(images) == 7  # Fig. 7, path, Fig. 8, Fig. 9, thickness, trajectory, thermograms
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
