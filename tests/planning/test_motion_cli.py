"""``thermoplan motion`` from a coverage JSON: writes a valid MotionPlanModel and a 12 ms CSV."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from api_schemas.coverage import CoverageResultModel, CoverageStatsModel
from api_schemas.motion import MotionPlanModel
from planning.cell import Cell


def _zero(annotation: object) -> object:
    text = str(annotation)
    if "dict" in text:
        return {}
    if "str" in text:
        return ""
    if "int" in text and "float" not in text:
        return 0
    return 0.0


def _coverage_json(path: Path, cell: Cell) -> int:
    """A CoverageResultModel with viewpoints at valid configurations of the demo cell."""
    robot = cell.robot
    rng = np.random.default_rng(2)
    vps = []
    while len(vps) < 3:
        q = np.clip(robot.home + rng.uniform(-0.8, 0.8, 6), robot.limits.lower, robot.limits.upper)
        if not cell.is_valid(q):
            continue
        T = robot.tcp(q)
        branches = [b for b in robot.ik(T) if cell.is_valid(b)]
        w = np.sqrt(max(0.0, 1 + np.trace(T[:3, :3]))) / 2
        R = T[:3, :3]
        quat = [
            w,
            (R[2, 1] - R[1, 2]) / (4 * w),
            (R[0, 2] - R[2, 0]) / (4 * w),
            (R[1, 0] - R[0, 1]) / (4 * w),
        ]
        vps.append(
            {
                "pose": {"position": T[:3, 3].tolist(), "quaternion_wxyz": quat},
                "q": q.tolist(),
                "q_branches": [b.tolist() for b in branches] or [q.tolist()],
                "target_point": (T[:3, 3] + 0.5 * T[:3, 2]).tolist(),
                "seen_face_count": 1,
                "mean_emissivity": 0.8,
            }
        )
    stats = {name: _zero(f.annotation) for name, f in CoverageStatsModel.model_fields.items()}
    model = CoverageResultModel.model_validate(
        {
            "area_coverage": 0.5,
            "mean_emissivity": 0.8,
            "viewpoints": vps,
            "lower_bound": 1.0,
            "gap": 0.0,
            "stats": stats,
        }
    )
    path.write_text(model.model_dump_json())
    return len(vps)


@pytest.mark.slow
def test_motion_command_writes_plan_json_and_csv(tmp_path: Path, demo_cell: Cell) -> None:
    from service.cli import app

    n = _coverage_json(tmp_path / "coverage.json", demo_cell)
    (tmp_path / "options.json").write_text(json.dumps({"seed": 3, "dwell": {"cooling_s": 10.0}}))
    result = CliRunner().invoke(
        app,
        [
            "motion",
            "--coverage",
            str(tmp_path / "coverage.json"),
            "--options",
            str(tmp_path / "options.json"),
            "--out",
            str(tmp_path / "plan.json"),
            "--csv",
            str(tmp_path / "plan.csv"),
            "--quiet",
        ],
    )
    assert result.exit_code == 0, result.output
    plan = MotionPlanModel.model_validate_json((tmp_path / "plan.json").read_text())
    assert sorted(plan.order) == list(range(n)) and plan.options.seed == 3
    assert plan.dwell_time_s == pytest.approx(n * 16.0)  # 1 + 5 + 10 s per viewpoint
    assert plan.cycle_time_s == pytest.approx(plan.motion_time_s + plan.dwell_time_s)
    rows = (tmp_path / "plan.csv").read_text().strip().splitlines()
    t = np.array([float(r.split(",")[0]) for r in rows[1:]])
    assert np.allclose(np.diff(t), 0.012) and t[-1] >= plan.cycle_time_s - 1e-9
    assert json.loads(result.stdout.strip().splitlines()[-1])["viewpoints"] == n


def test_motion_command_rejects_bad_options(tmp_path: Path) -> None:
    from service.cli import app

    (tmp_path / "options.json").write_text(json.dumps({"timing": {"speed_override": 2.0}}))
    result = CliRunner().invoke(
        app,
        ["motion", "--options", str(tmp_path / "options.json"), "--out", str(tmp_path / "p.json")],
    )
    assert result.exit_code == 2
    assert "speed_override" in result.output


def test_motion_command_rejects_a_malformed_part_pose(tmp_path: Path) -> None:
    from service.cli import app

    result = CliRunner().invoke(
        app,
        [
            "motion",
            "--part",
            "demo:plate",
            "--part-pose",
            '{"position": [1, 2]}',
            "--out",
            str(tmp_path / "p.json"),
            "--quiet",
        ],
    )
    assert result.exit_code == 2
    assert "quaternion_wxyz" in result.output or "position" in result.output
