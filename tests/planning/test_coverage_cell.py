"""plan_coverage with the real KR16 cell, and the ``thermoplan coverage`` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from api_schemas.coverage import CandidateOptionsModel, CoverageOptionsModel
from planning.camera import Camera
from planning.cell import build_cell
from planning.coverage import plan_coverage
from planning.parts import tube
from planning.robot import load_robot


@pytest.mark.slow
def test_tube_in_the_real_cell_every_view_is_reachable_and_valid() -> None:
    part = tube()
    robot = load_robot("kr16_2")
    cell = build_cell(robot, part)
    opts = CoverageOptionsModel(
        candidates=CandidateOptionsModel(n_samples=60), seed=5, time_limit_s=3.0
    )
    res = plan_coverage(part, cell, Camera(), opts)
    assert res.area_coverage >= 0.8
    assert len(res.viewpoints) <= res.stats.greedy_viewpoints
    s = res.stats
    assert s.n_candidates_reachable + sum(s.dropped.values()) == s.n_candidates_generated
    for v in res.viewpoints:
        # the chosen branch puts the camera optical frame exactly at the pose, collision-free
        np.testing.assert_allclose(robot.tcp(v.q), v.pose, atol=1e-6)
        assert cell.is_valid(v.q)
        assert all(cell.is_valid(q) for q in v.q_branches)


@pytest.mark.slow
def test_cli_writes_schema_json_and_png(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from api_schemas.coverage import CoverageResultModel
    from service.cli import app

    opts = tmp_path / "opts.yaml"
    opts.write_text("candidates: {n_samples: 40, tilts_rad: [0.0]}\ntime_limit_s: 2\n")
    out = tmp_path / "res.json"
    r = CliRunner().invoke(
        app, ["coverage", "--part", "demo:tube", "--options", str(opts), "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    model = CoverageResultModel.model_validate(json.loads(out.read_text()))
    assert 0 < model.area_coverage <= 1 and model.viewpoints
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = CliRunner().invoke(app, ["coverage", "--part", "demo:nope", "--out", str(out)])
    assert bad.exit_code != 0 and "allowed" in bad.output


@pytest.mark.slow
def test_demo_frame_default_plan_beats_the_greedy(demo_cell) -> None:
    part, cell = demo_cell.part, demo_cell  # the bicycle frame in the default cell
    opts = CoverageOptionsModel(candidates=CandidateOptionsModel(n_samples=150), time_limit_s=5.0)
    res = plan_coverage(part, cell, Camera(), opts)
    s = res.stats
    assert res.area_coverage >= 0.8
    assert res.mean_emissivity >= 0.78
    assert res.area_coverage >= s.target_coverage_effective - 1e-9
    assert res.mean_emissivity >= s.target_mean_emissivity_effective - 1e-9
    assert len(res.viewpoints) < s.greedy_viewpoints  # fewer views than the paper's greedy
    assert res.lower_bound <= len(res.viewpoints)
