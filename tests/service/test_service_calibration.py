"""The calibration and registration job kinds end to end, and the cell carrying their results."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation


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
