"""``thermoplan calibrate camera|hand-eye`` and ``thermoplan register``: files in, files out."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from service.cli import app


def _invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def test_hand_eye_cli_writes_x_json(tmp_path: Path) -> None:
    from planning.calibration.synthetic import synthetic_hand_eye_pairs
    from planning.robot import camera_mount, load_robot

    d = synthetic_hand_eye_pairs(load_robot("kr16_2"), camera_mount(), 12, seed=1)
    pairs = tmp_path / "PAIRS.json"
    pairs.write_text(
        json.dumps(
            {
                "world_from_flange": [T.tolist() for T in d.world_from_flange],
                "camera_from_target": [T.tolist() for T in d.camera_from_target],
                "pose_frame": "link6",  # (forward kinematics, not the controller's $FLANGE)
            }
        )
    )
    out = tmp_path / "X.json"
    r = _invoke("calibrate", "hand-eye", str(pairs), "--out", str(out))
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    X = np.array(doc["flange_from_camera"])
    assert np.linalg.norm(X[:3, 3] - camera_mount()[:3, 3]) < 1e-3
    assert np.array(doc["world_from_target"]).shape == (4, 4)
    assert doc["translation_rms_m"] > 0 and len(doc["solvers"]) == 6


def test_hand_eye_cli_bad_input_names_the_argument(tmp_path: Path) -> None:
    bad = tmp_path / "PAIRS.json"
    bad.write_text(json.dumps({"world_from_flange": [], "camera_from_target": []}))
    r = _invoke("calibrate", "hand-eye", str(bad), "--out", str(tmp_path / "X.json"))
    assert r.exit_code == 2 and "PAIRS" in r.output
    good = tmp_path / "P2.json"
    good.write_text(json.dumps({"world_from_flange": [np.eye(4).tolist()] * 3,
                                "camera_from_target": [np.eye(4).tolist()] * 3}))  # fmt: skip
    r = _invoke("calibrate", "hand-eye", str(good), "--out", "x.json", "--methods", "nope")
    assert r.exit_code == 2 and "--methods" in r.output


@pytest.mark.slow
def test_camera_cli_calibrates_from_png_images(tmp_path: Path) -> None:
    import cv2
    from scipy.spatial.transform import Rotation

    from api_schemas.kinds.calibration import CalibrationPatternModel
    from planning.calibration import pattern_points, render_targets
    from planning.camera import Camera

    cam = Camera(width_px=320, height_px=256, pixel_pitch_m=34e-6, distortion=(-0.2, 0.05, 0, 0, 0))
    pat = CalibrationPatternModel(kind="circles", columns=7, rows=5, spacing_m=0.03)
    rng = np.random.default_rng(0)
    poses = []
    for _ in range(8):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", rng.uniform(-25, 25, 3), degrees=True).as_matrix()
        T[:3, 3] = [rng.uniform(-0.1, 0.1), rng.uniform(-0.07, 0.07), 0.5]
        T[:3, 3] -= T[:3, :3] @ pattern_points(pat).mean(axis=0)
        poses.append(T)
    paths = []
    for k, img in enumerate(render_targets(cam, np.array(poses), pat, supersample=2)):
        paths.append(tmp_path / f"view{k}.png")
        cv2.imwrite(str(paths[-1]), img)
    out = tmp_path / "K.json"
    r = _invoke(
        "calibrate", "camera", *map(str, paths), "--pattern", "circles", "--columns", "7",
        "--rows", "5", "--spacing-mm", "30", "--pixel-pitch-um", "34", "--out", str(out),
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert doc["fx_px"] == pytest.approx(cam.focal_px, rel=5e-3)
    assert doc["rms_px"] < 0.3
    r = _invoke("calibrate", "camera", *map(str, paths), "--pattern", "hexagons")
    assert r.exit_code == 2 and "--pattern" in r.output


@pytest.mark.slow
def test_register_cli_writes_reg_json_and_refuses_a_wrong_part(tmp_path: Path) -> None:
    from planning.cell.spec import default_part_pose
    from planning.parts import bicycle_frame
    from planning.registration import perturbed_pose, synthetic_scan, write_scan

    frame = bicycle_frame()
    truth = perturbed_pose(default_part_pose(frame), 0.01, np.deg2rad(1.0), seed=2)
    scan = tmp_path / "scan.pcd"
    write_scan(scan, synthetic_scan(frame.mesh, truth, 10_000, seed=2) * 1e3)  # in mm
    out = tmp_path / "REG.json"
    r = _invoke("register", str(scan), "--part", "bicycle-frame", "--scan-units", "mm",
                "--out", str(out))  # fmt: skip
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    W = np.array(doc["world_from_part"])
    assert np.linalg.norm(W[:3, 3] - truth[:3, 3]) < 1e-3
    assert doc["fitness"] > 0.85 and doc["rmse_m"] < 1e-3
    r = _invoke("register", str(scan), "--part", "demo:plate", "--scan-units", "mm",
                "--out", str(tmp_path / "bad.json"))  # fmt: skip
    assert r.exit_code == 2 and "does not match" in r.output
    r = _invoke("register", str(scan), "--part", "bicycle-frame", "--scan-units", "km",
                "--out", str(out))  # fmt: skip
    assert r.exit_code == 2 and "--scan-units" in r.output
