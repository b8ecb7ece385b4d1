"""The calibration and registration job kinds end to end, and the cell carrying their results."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from api_schemas.camera import CameraModel
from api_schemas.kinds.calibration import CalibrationPatternModel
from api_schemas.kinds.coverage import CoverageJobRequest
from service.jobs.context import JobContext
from service.jobs.inputs import options_camera


def _submit(client: Any, run_jobs: Any, body: dict[str, Any]) -> dict[str, Any]:
    r = client.post("/v1/jobs", json=body)
    assert r.status_code == 202, r.text
    run_jobs()
    return client.get(f"/v1/jobs/{r.json()['id']}").json()


def test_hand_eye_job_calibrates_the_cell_tool(client: Any, run_jobs: Any) -> None:
    from planning.calibration.synthetic import perturb_pose, synthetic_hand_eye_pairs
    from planning.robot import camera_mount, load_robot

    truth = perturb_pose(camera_mount(), 4e-3, np.deg2rad(0.8), np.random.default_rng(2))
    d = synthetic_hand_eye_pairs(load_robot("kr16_2"), truth, 15, seed=6)
    cell = client.post("/v1/cells", json={"name": "calibrated"}).json()
    job = _submit(
        client,
        run_jobs,
        {
            "kind": "calibration",
            "cell_id": cell["id"],
            "pairs": {
                "world_from_flange": [T.tolist() for T in d.world_from_flange],
                "camera_from_target": [T.tolist() for T in d.camera_from_target],
                "pose_frame": "link6",  # (forward kinematics, not the controller's $FLANGE)
            },
        },
    )
    assert job["state"] == "succeeded", job["error"]
    res = job["result"]
    assert res["kind"] == "calibration" and res["intrinsics"] is None
    X = np.array(res["hand_eye"]["flange_from_camera"])
    assert np.linalg.norm(X[:3, 3] - truth[:3, 3]) < 1e-3
    assert Rotation.from_matrix(X[:3, :3].T @ truth[:3, :3]).magnitude() < np.deg2rad(0.1)
    tool = res["tool"]
    assert tool["calibration"]["n_pairs"] == 15
    np.testing.assert_allclose(tool["flange_from_tcp"]["position"], X[:3, 3], atol=1e-12)
    # the calibrated tool goes into a cell resource as is
    r = client.post("/v1/cells", json={"name": "after", "tool": tool})
    assert r.status_code == 201, r.text
    stored = client.get(f"/v1/cells/{r.json()['id']}").json()
    assert stored["tool"]["calibration"] == tool["calibration"]
    names = {a["name"] for a in client.get(f"/v1/jobs/{job['id']}/artifacts").json()["artifacts"]}
    assert "hand_eye.json" in names


def test_calibration_job_needs_inputs(client: Any) -> None:
    r = client.post("/v1/jobs", json={"kind": "calibration"})
    assert r.status_code == 422
    assert "observations" in r.text


@pytest.mark.slow
def test_registration_job_finds_the_part_and_refuses_another(client: Any, run_jobs: Any) -> None:
    from planning.cell.spec import default_part_pose
    from planning.parts import bicycle_frame, plate
    from planning.registration import perturbed_pose, synthetic_scan

    frame = bicycle_frame()
    truth = perturbed_pose(default_part_pose(frame), 0.015, np.deg2rad(2.0), seed=8)
    scan = synthetic_scan(frame.mesh, truth, 8000, seed=8)
    job = _submit(
        client,
        run_jobs,
        {"kind": "registration", "part": {"demo": "bicycle-frame"}, "scan_points_m": scan.tolist()},
    )
    assert job["state"] == "succeeded", job["error"]
    W = np.array(job["result"]["world_from_part"])
    assert np.linalg.norm(W[:3, 3] - truth[:3, 3]) < 1e-3
    assert job["result"]["fitness"] > 0.85 and job["result"]["rmse_m"] < 1e-3
    wrong = synthetic_scan(plate().mesh, default_part_pose(frame), 3000, view_dir=None, seed=9)
    job = _submit(
        client,
        run_jobs,
        {
            "kind": "registration",
            "part": {"demo": "bicycle-frame"},
            "scan_points_m": wrong.tolist(),
        },
    )
    assert job["state"] == "failed"
    assert "does not match the part" in str(job["error"])


def test_intrinsics_job_from_observed_points(client: Any, run_jobs: Any) -> None:
    from planning.calibration import pattern_points
    from planning.camera import Camera

    cam = Camera(distortion=(-0.2, 0.05, 0.0, 0.0, 0.0), principal_point_px=(322.0, 250.0))
    pat = CalibrationPatternModel()
    obj = pattern_points(pat)
    rng = np.random.default_rng(0)
    views = []
    for _ in range(8):
        R = Rotation.from_euler("xyz", rng.uniform(-30, 30, 3), degrees=True).as_matrix()
        t = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08), 0.5]) - R @ obj.mean(0)
        uv = cam.project(obj @ R.T + t) - 0.5 + rng.normal(0, 0.05, (len(obj), 2))
        views.append(uv.tolist())
    job = _submit(
        client,
        run_jobs,
        {
            "kind": "calibration",
            "observations": {"width_px": 640, "height_px": 512, "image_points_px": views},
        },
    )
    assert job["state"] == "succeeded", job["error"]
    k = job["result"]["intrinsics"]
    assert k["fx_px"] == pytest.approx(cam.focal_px, rel=2e-3)
    assert k["cx_px"] + 0.5 == pytest.approx(322.0, abs=1.0)
    assert k["rms_px"] == pytest.approx(0.05 * np.sqrt(2), rel=0.3)
    assert job["result"]["hand_eye"] is None and job["result"]["tool"] is None


@pytest.mark.slow
def test_a_coverage_job_in_a_calibrated_cell_carries_the_residuals(
    client: Any, run_jobs: Any, app: Any, settings: Any
) -> None:
    """Calibration job (intrinsics + hand-eye) -> cell with its tool -> a coverage job using
    the cell and the calibration job's camera: its result names the calibration job and shows
    its residuals, and the calibrated camera is the one used."""
    from planning.calibration import pattern_points
    from planning.calibration.synthetic import perturb_pose, synthetic_hand_eye_pairs
    from planning.camera import Camera
    from planning.robot import camera_mount, load_robot

    cam = Camera(distortion=(-0.2, 0.05, 0.0, 0.0, 0.0))
    obj = pattern_points(CalibrationPatternModel())
    rng = np.random.default_rng(3)
    views = []
    for _ in range(8):
        R = Rotation.from_euler("xyz", rng.uniform(-30, 30, 3), degrees=True).as_matrix()
        t = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08), 0.5]) - R @ obj.mean(0)
        views.append(
            (cam.project(obj @ R.T + t) - 0.5 + rng.normal(0, 0.05, (len(obj), 2))).tolist()
        )
    truth = perturb_pose(camera_mount(), 3e-3, np.deg2rad(0.5), np.random.default_rng(4))
    d = synthetic_hand_eye_pairs(load_robot("kr16_2"), truth, 15, seed=7)
    calib = _submit(
        client,
        run_jobs,
        {
            "kind": "calibration",
            "observations": {"width_px": 640, "height_px": 512, "image_points_px": views},
            "pairs": {
                "world_from_flange": [T.tolist() for T in d.world_from_flange],
                "camera_from_target": [T.tolist() for T in d.camera_from_target],
                "pose_frame": "link6",  # (forward kinematics, not the controller's $FLANGE)
            },
        },
    )
    assert calib["state"] == "succeeded", calib["error"]
    res = calib["result"]
    assert res["camera"]["distortion"][0] == pytest.approx(-0.2, abs=0.02)
    registration = {"fitness": 0.93, "rmse_m": 4e-4, "n_scan_points": 5000, "job_id": "reg-1"}
    cell = client.post(
        "/v1/cells",
        json={"name": "calibrated", "tool": res["tool"], "part_registration": registration},
    ).json()
    fast = {
        "candidates": {"n_samples": 40, "tilts_rad": [0.0], "rolls_rad": [0.0]},
        "max_viewpoints": 3,
        "improve": False,
    }
    body = {"part": {"demo": "plate"}, "cell_id": cell["id"], "calibration_job_id": calib["id"]}
    cov = _submit(
        client,
        run_jobs,
        {**body, "kind": "coverage", "options": fast},
    )
    assert cov["state"] == "succeeded", cov["error"]
    prov = cov["result"]["provenance"]
    he, k = res["hand_eye"], res["intrinsics"]
    assert prov["cell_id"] == cell["id"]
    assert prov["camera"] == {"job_id": calib["id"], "reprojection_rms_px": k["rms_px"]}
    assert prov["tool_calibration"] == {
        "method": he["method"],
        "n_pairs": 15,
        "rotation_rms_rad": he["rotation_rms_rad"],
        "translation_rms_m": he["translation_rms_m"],
        "intrinsics_rms_px": k["rms_px"],
        "job_id": calib["id"],
    }
    assert prov["part_registration"] == registration
    # the calibrated camera is the one the job resolves (as its worker does)
    ctx = JobContext("j", 1, "w", app.state.store, settings)
    stored = CoverageJobRequest.model_validate(cov["request"])
    used = options_camera(stored.cell_id, stored.options, ctx, stored.calibration_job_id)
    assert used == Camera.from_schema(CameraModel.model_validate(res["camera"]))
    assert used.distortion[0] == pytest.approx(-0.2, abs=0.02)
    # one camera per request: options.camera and calibration_job_id together are refused
    both = {**body, "kind": "coverage", "options": {"camera": {}}}
    r = client.post("/v1/jobs", json=both)
    assert r.status_code == 422 and "calibration_job_id" in r.text
    # a job in the default cell used nothing calibrated: no provenance block
    plain = _submit(
        client, run_jobs, {"kind": "coverage", "part": {"demo": "plate"}, "options": fast}
    )
    assert plain["state"] == "succeeded" and plain["result"]["provenance"] is None
