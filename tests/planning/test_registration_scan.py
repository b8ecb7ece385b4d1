"""Part registration from synthetic scans with a known pose; wrong parts refused; scan files."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from api_schemas.kinds.registration import RegistrationOptionsModel
from planning.cell.spec import default_part_pose
from planning.parts import bicycle_frame, plate
from planning.registration import (
    RegistrationError,
    ScanMismatchError,
    perturbed_pose,
    read_scan,
    register_scan,
    synthetic_scan,
    write_scan,
)


@pytest.fixture(scope="module")
def frame():
    return bicycle_frame()


@pytest.fixture(scope="module")
def nominal(frame) -> np.ndarray:
    return default_part_pose(frame)


def _errors(W: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    return (
        float(np.linalg.norm(W[:3, 3] - truth[:3, 3])),
        float(Rotation.from_matrix(W[:3, :3].T @ truth[:3, :3]).magnitude()),
    )


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_pose_within_1mm_0p1deg_from_a_noisy_cropped_scan_with_outliers(
    frame, nominal, seed
) -> None:
    # the part sits 2 cm and 3 deg off its nominal placement
    truth = perturbed_pose(nominal, 0.02, np.deg2rad(3.0), seed=seed)
    scan = synthetic_scan(frame.mesh, truth, 30_000, seed=seed)  # 0.5 mm, 30 % crop, 10 % out
    res = register_scan(scan, frame.mesh, nominal)
    dt, dr = _errors(np.array(res.world_from_part), truth)
    assert dt < 1e-3 and dr < np.deg2rad(0.1), (dt, np.rad2deg(dr))
    # fitness: the 10 % outliers (1/11 of the points) are off the part, the rest on it
    assert 0.85 < res.fitness < 0.93
    # RMSE: the 0.5 mm noise along the normal
    assert res.rmse_m == pytest.approx(0.5e-3, rel=0.1)
    assert res.correction_m == pytest.approx(0.02, abs=1e-3)


@pytest.mark.slow
def test_global_initialisation_finds_a_part_put_on_turned(frame, nominal) -> None:
    turn = np.eye(4)
    turn[:3, :3] = Rotation.from_euler("z", 150, degrees=True).as_matrix()
    centre = nominal[:3, :3] @ frame.mesh.centroid + nominal[:3, 3]
    truth = nominal.copy()
    truth[:3, :3] = turn[:3, :3] @ nominal[:3, :3]
    truth[:3, 3] = turn[:3, :3] @ (nominal[:3, 3] - centre) + centre + [0.01, -0.015, 0.0]
    scan = synthetic_scan(frame.mesh, truth, 30_000, seed=3)
    res = register_scan(scan, frame.mesh, nominal)
    dt, dr = _errors(np.array(res.world_from_part), truth)
    assert dt < 1e-3 and dr < np.deg2rad(0.1)
    # without the yaw hypotheses the ICP from the nominal pose ends in a wrong minimum
    with pytest.raises(ScanMismatchError):
        register_scan(scan, frame.mesh, nominal, RegistrationOptionsModel(yaw_hypotheses=1))


def test_a_scan_of_the_wrong_part_is_refused(frame, nominal) -> None:
    other = plate()
    pose = np.eye(4)
    pose[:3, 3] = nominal[:3, 3] + [0.0, 0.0, 0.2]
    scan = synthetic_scan(other.mesh, pose, 20_000, view_dir=None, seed=4)
    with pytest.raises(ScanMismatchError, match="does not match the part"):
        register_scan(scan, frame.mesh, nominal)


@pytest.mark.parametrize("suffix", [".ply", ".pcd", ".xyz"])
def test_scan_files_round_trip(tmp_path, suffix) -> None:
    pts = np.random.default_rng(5).normal(size=(500, 3))
    path = tmp_path / f"scan{suffix}"
    write_scan(path, pts)
    np.testing.assert_allclose(read_scan(path), pts, atol=1e-6)
    np.testing.assert_allclose(read_scan(path, scale=1e-3), pts * 1e-3, atol=1e-9)


def test_ascii_pcd_and_xyz_with_header(tmp_path) -> None:
    p = tmp_path / "a.pcd"
    p.write_text(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
        "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 9\n4 5 6 9\n"
    )
    np.testing.assert_allclose(read_scan(p), [[1, 2, 3], [4, 5, 6]])
    q = tmp_path / "b.csv"
    q.write_text("x,y,z\n1,2,3\n4,5,6\n")
    np.testing.assert_allclose(read_scan(q), [[1, 2, 3], [4, 5, 6]])


def test_bad_scans_are_refused(tmp_path, frame, nominal) -> None:
    with pytest.raises(RegistrationError, match="does not exist"):
        read_scan(tmp_path / "missing.ply")
    bad = tmp_path / "scan.obj"
    bad.write_text("v 0 0 0\n")
    with pytest.raises(RegistrationError, match="unknown suffix"):
        read_scan(bad)
    with pytest.raises(RegistrationError, match="at least 10"):
        register_scan(np.zeros((5, 3)), frame.mesh, nominal)
