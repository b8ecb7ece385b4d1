"""Per-face mapping uncertainty against an independent recomputation: the views are re-cast
from perturbed poses and the mapped pixels' moves (and the values they pick up) measured."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from api_schemas.provenance import (
    DEFAULT_ROTATION_SIGMA_RAD,
    DEFAULT_TRANSLATION_SIGMA_M,
    PoseUncertaintyModel,
    ProvenanceModel,
)
from api_schemas.robot import PartRegistrationModel, ToolCalibrationModel
from planning.calibration.sensitivity import error_pose, pixel_hits
from planning.camera import Camera, look_at
from planning.mapping import mapping_uncertainty, pose_uncertainty
from thermal.mapping import CameraView, map_to_mesh

# the paper's field of view at a quarter of its resolution, with a calibrated (barrel) lens
CAM = Camera(width_px=160, height_px=128, pixel_pitch_m=68e-6, distortion=(-0.2, 0.05, 0, 0, 0))
SIGMA = PoseUncertaintyModel(
    translation_sigma_m=1e-3, rotation_sigma_rad=float(np.deg2rad(0.1)), source="hand-eye"
)


def _plane() -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=(0.8, 0.6, 0.002))
    v, f = trimesh.remesh.subdivide_to_size(box.vertices, box.faces, 0.006)
    return trimesh.Trimesh(v, f)


def _views() -> np.ndarray:
    """Head-on, 30 and 50 deg oblique views of the plane's centre from 0.5 m."""
    eyes = [0.5 * np.array([np.sin(a), 0.0, np.cos(a)]) for a in np.deg2rad([0.0, 30.0, 50.0])]
    return np.stack([look_at(e, np.zeros(3), np.array([0.0, 1.0, 0.0])) for e in eyes])


def _mapped(mesh: trimesh.Trimesh, poses: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The view each face is taken from (a real mapping of a per-pixel image)."""
    views = [
        CameraView(CAM.intrinsics, P, np.ones((CAM.height_px, CAM.width_px)), None, CAM.pixel_rays)
        for P in poses
    ]
    return map_to_mesh(mesh, views).face_view


def test_the_bound_holds_the_moves_of_re_cast_pixels() -> None:
    mesh, poses = _plane(), _views()
    x = mesh.triangles_center[:, 0]
    ramp = 3e-3 + 2e-3 * x  # a wall tapering 2 mm per m
    face_view = _mapped(mesh, poses, ramp)
    u = mapping_uncertainty(mesh, poses, face_view, ramp, SIGMA)
    top = mesh.face_normals[:, 2] > 0.99
    rng = np.random.default_rng(5)
    inter = RayMeshIntersector(mesh)
    ratio, dv, spread = [], [], []
    for v, P in enumerate(poses):
        f0, x0 = pixel_hits(inter, CAM, P, stride=2)
        for _ in range(6):
            E = error_pose(SIGMA.translation_sigma_m, SIGMA.rotation_sigma_rad, rng)
            f1, x1 = pixel_hits(inter, CAM, P @ E, stride=2)
            ok = (f0 >= 0) & (f1 >= 0)
            ok[ok] &= top[f0[ok]] & top[f1[ok]] & (face_view[f0[ok]] == v)
            ratio.append(np.linalg.norm(x1[ok] - x0[ok], axis=1) / u.displacement_m[f0[ok]])
            dv.append(np.abs(ramp[f1[ok]] - ramp[f0[ok]]))
            spread.append(u.value_spread[f0[ok]])
    r = np.concatenate(ratio)
    assert r.size > 20000
    # |t + R r| / cos <= sqrt(2) hypot(t, R r) / cos: every move within the first-order bound
    assert np.percentile(r, 99.9) <= np.sqrt(2.0) * 1.05
    assert np.median(r) > 0.4  # and the bound is not vacuous
    # the thickness a moved pixel picks up: on average the spread the estimate gives
    mean_dv, mean_spread = np.concatenate(dv).mean(), np.concatenate(spread).mean()
    assert 0.3 * mean_spread < mean_dv < 1.5 * mean_spread


def test_an_oblique_view_is_more_uncertain_than_a_head_on_one() -> None:
    mesh, poses = _plane(), _views()
    centre = np.argmin(np.linalg.norm(mesh.triangles_center[:, :2], axis=1))
    d = []
    for v in range(3):
        fv = np.full(len(mesh.faces), -1)
        fv[centre] = v
        d.append(mapping_uncertainty(mesh, poses, fv, np.ones(len(fv)), SIGMA).displacement_m)
    head_on = np.hypot(1e-3, 0.5 * np.deg2rad(0.1))
    assert d[0][centre] == pytest.approx(head_on, rel=2e-2)
    assert d[2][centre] == pytest.approx(head_on / np.cos(np.deg2rad(50.0)), rel=3e-2)
    assert np.isnan(d[0][(np.arange(len(fv)) != centre)]).all()


def test_pose_uncertainty_from_the_residuals_or_the_stated_default() -> None:
    none = pose_uncertainty(None)
    assert none.source == "default"
    assert none.translation_sigma_m == pytest.approx(np.sqrt(2) * DEFAULT_TRANSLATION_SIGMA_M)
    assert none.rotation_sigma_rad == pytest.approx(np.sqrt(2) * DEFAULT_ROTATION_SIGMA_RAD)
    cal = ToolCalibrationModel(
        method="park", n_pairs=15, rotation_rms_rad=4e-4, translation_rms_m=3e-4
    )
    reg = PartRegistrationModel(fitness=0.9, rmse_m=4e-4, n_scan_points=5000)
    both = pose_uncertainty(
        ProvenanceModel(cell_id="c", tool_calibration=cal, part_registration=reg)
    )
    assert both.source == "hand-eye+registration"
    assert both.translation_sigma_m == pytest.approx(5e-4)  # 3-4-5
    assert both.rotation_sigma_rad == pytest.approx(4e-4)
    mount_only = pose_uncertainty(ProvenanceModel(cell_id="c", tool_calibration=cal))
    assert mount_only.source == "hand-eye+default"
    assert mount_only.translation_sigma_m == pytest.approx(np.hypot(3e-4, 2e-3))
