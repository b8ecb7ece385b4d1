"""Hand-eye calibration against a known mount: random KR 16-2 poses (IK/FK) plus pose noise."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from api_schemas.kinds.calibration import HandEyeOptionsModel, HandEyePairsModel
from planning.calibration.errors import CalibrationError
from planning.calibration.hand_eye import (
    calibrate_hand_eye,
    hand_eye_residuals,
    pairs_from_model,
)
from planning.calibration.synthetic import perturb_pose, synthetic_hand_eye_pairs
from planning.robot import ThermographyTool, camera_mount, load_robot
from planning.robot.tool import ThermographyTool as Tool


@pytest.fixture(scope="module")
def robot():
    return load_robot("kr16_2")


@pytest.fixture(scope="module")
def mount() -> np.ndarray:
    # the designed mount, off by 5 mm and 1 deg: what a calibration has to find
    return perturb_pose(camera_mount(), 5e-3, np.deg2rad(1.0), np.random.default_rng(7))


def _errors(X: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    dt = float(np.linalg.norm(X[:3, 3] - truth[:3, 3]))
    dr = float(Rotation.from_matrix(X[:3, :3].T @ truth[:3, :3]).magnitude())
    return dt, dr


def test_noise_free_pairs_give_the_mount_exactly(robot, mount) -> None:
    d = synthetic_hand_eye_pairs(
        robot, mount, 8, noise_m=0.0, noise_rad=0.0, flange_noise_m=0.0, flange_noise_rad=0.0
    )
    res = calibrate_hand_eye(d.world_from_flange, d.camera_from_target)
    dt, dr = _errors(np.array(res.flange_from_camera), mount)
    assert dt < 1e-6 and dr < 1e-7
    dt, dr = _errors(np.array(res.world_from_target), d.world_from_target)
    assert dt < 1e-6 and dr < 1e-7
    assert res.translation_rms_m < 1e-6
    assert {s.method for s in res.solvers} >= {"tsai", "park", "horaud", "andreff", "daniilidis"}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mount_within_1mm_and_0p1deg_from_15_noisy_pairs(robot, mount, seed) -> None:
    d = synthetic_hand_eye_pairs(robot, mount, 15, seed=seed)  # 0.5 mm / 0.05 deg detection
    res = calibrate_hand_eye(d.world_from_flange, d.camera_from_target)
    dt, dr = _errors(np.array(res.flange_from_camera), mount)
    assert dt < 1e-3, f"mount translation off by {dt * 1e3:.2f} mm"
    assert dr < np.deg2rad(0.1), f"mount rotation off by {np.rad2deg(dr):.3f} deg"
    dt, dr = _errors(np.array(res.world_from_target), d.world_from_target)
    assert dt < 2e-3 and dr < np.deg2rad(0.1)
    # the chosen solver has the smallest score of all that ran
    chosen = next(s for s in res.solvers if s.method == res.method)
    assert chosen.score_m == min(s.score_m for s in res.solvers)
    # the reported residuals are the spread the noise implies (0.5 mm per axis, 3 axes)
    assert 0.3e-3 < res.translation_rms_m < 3e-3


def test_residuals_are_an_independent_recomputation(robot, mount) -> None:
    d = synthetic_hand_eye_pairs(robot, mount, 10, seed=3)
    res = calibrate_hand_eye(d.world_from_flange, d.camera_from_target)
    X = np.array(res.flange_from_camera)
    per_pair = [d.world_from_flange[k] @ X @ d.camera_from_target[k] for k in range(10)]
    centre = np.mean([T[:3, 3] for T in per_pair], axis=0)
    rms = np.sqrt(np.mean([np.sum((T[:3, 3] - centre) ** 2) for T in per_pair]))
    assert res.translation_rms_m == pytest.approx(rms, rel=1e-9)
    _, rot, _ = hand_eye_residuals(d.world_from_flange, d.camera_from_target, X)
    assert np.sqrt(np.mean(rot**2)) == pytest.approx(res.rotation_rms_rad, rel=1e-9)


def test_pairs_json_round_trip_and_tool_update(robot, mount) -> None:
    d = synthetic_hand_eye_pairs(robot, mount, 6, seed=4)
    model = HandEyePairsModel(
        world_from_flange=[T.tolist() for T in d.world_from_flange],
        camera_from_target=[T.tolist() for T in d.camera_from_target],
        pose_frame="link6",
    )
    wf, ct = pairs_from_model(HandEyePairsModel.model_validate_json(model.model_dump_json()))
    np.testing.assert_allclose(wf, d.world_from_flange, atol=1e-12)
    res = calibrate_hand_eye(wf, ct, HandEyeOptionsModel(methods=["park"], refine=False))
    assert res.method == "park" and [s.method for s in res.solvers] == ["park"]
    from api_schemas.robot import ToolCalibrationModel

    cal = ToolCalibrationModel(
        method=res.method,
        n_pairs=res.n_pairs,
        rotation_rms_rad=res.rotation_rms_rad,
        translation_rms_m=res.translation_rms_m,
    )
    tool = ThermographyTool().with_calibrated_camera(np.array(res.flange_from_camera), cal)
    again = Tool.from_schema(tool.to_schema())
    np.testing.assert_allclose(again.flange_from_tcp, res.flange_from_camera, atol=1e-12)
    assert again.calibration == cal
    assert ThermographyTool().to_schema().calibration is None


def test_degenerate_motion_and_bad_input_are_refused(robot, mount) -> None:
    d = synthetic_hand_eye_pairs(robot, mount, 4, seed=5)
    same = np.repeat(d.world_from_flange[:1], 4, axis=0)
    with pytest.raises(CalibrationError, match="rotate the flange"):
        calibrate_hand_eye(same, d.camera_from_target)
    with pytest.raises(CalibrationError, match=r"same|one each"):
        calibrate_hand_eye(d.world_from_flange, d.camera_from_target[:3])
    bad = d.camera_from_target.copy()
    bad[1, :3, :3] *= 2.0
    with pytest.raises(CalibrationError, match=r"camera_from_target\[1\]"):
        calibrate_hand_eye(d.world_from_flange, bad)
    with pytest.raises(ValueError, match="same number"):
        HandEyePairsModel(
            world_from_flange=[np.eye(4).tolist()] * 3, camera_from_target=[np.eye(4).tolist()] * 4
        )


def _tool0() -> np.ndarray:
    """ROS-I's tool0 in link 6, rebuilt from its URDF joint (rpy = 0, pi/2, 0) with scipy,
    not from the project's constant."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [0.0, 90.0, 0.0], degrees=True).as_matrix()
    return T


def test_controller_flange_poses_are_read_as_flange_and_the_mount_comes_back_in_it(
    robot, mount
) -> None:
    """PAIRS.json with the poses the controller reports ($FLANGE = tool0, the default frame):
    the mount comes out in $FLANGE (matrix and KRL FRAME) and, converted, in link 6."""
    d = synthetic_hand_eye_pairs(
        robot, mount, 8, noise_m=0.0, noise_rad=0.0, flange_noise_m=0.0, flange_noise_rad=0.0
    )
    tool0 = _tool0()
    flange_poses = [T @ tool0 for T in d.world_from_flange]  # what the KUKA reports
    model = HandEyePairsModel(
        world_from_flange=[T.tolist() for T in flange_poses],
        camera_from_target=[T.tolist() for T in d.camera_from_target],
    )
    assert model.pose_frame == "kuka_flange"
    wf, ct = pairs_from_model(model)
    np.testing.assert_allclose(wf, d.world_from_flange, atol=1e-12)
    res = calibrate_hand_eye(wf, ct)
    want = np.linalg.inv(tool0) @ mount  # the camera seen from $FLANGE
    dt, dr = _errors(np.array(res.kuka_flange_from_camera), want)
    assert dt < 1e-6 and dr < 1e-6
    dt, dr = _errors(np.array(res.flange_from_camera), mount)
    assert dt < 1e-6 and dr < 1e-6
    k = res.kuka_tool
    assert k is not None
    np.testing.assert_allclose([k.x_mm, k.y_mm, k.z_mm], want[:3, 3] * 1000, atol=1e-3)
    zyx = Rotation.from_matrix(want[:3, :3]).as_euler("ZYX", degrees=True)  # KUKA A, B, C
    np.testing.assert_allclose([k.a_deg, k.b_deg, k.c_deg], zyx, atol=1e-4)
    assert "$FLANGE" in res.frames and "link 6" in res.frames
    # the same numbers read as link-6 poses give another mount: the frame is not a no-op
    wrong = pairs_from_model(model.model_copy(update={"pose_frame": "link6"}))[0]
    off = calibrate_hand_eye(wrong, ct, HandEyeOptionsModel(methods=["park"], refine=False))
    assert _errors(np.array(off.flange_from_camera), mount)[1] > 0.5
