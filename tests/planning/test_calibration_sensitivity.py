"""Mapping sensitivity to calibration errors: analytic displacements on a plane, thickness."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planning.calibration.errors import CalibrationError
from planning.calibration.sensitivity import (
    face_mapping_uncertainty,
    face_value_uncertainty,
    mapping_sensitivity,
)
from planning.camera import Camera, look_at

CAM = Camera(width_px=160, height_px=128, pixel_pitch_m=68e-6)  # the paper's FOV, 1/4 res


def _plane(size: float = 2.0, step: float = 0.02) -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=(size, size, 0.001))
    v, f = trimesh.remesh.subdivide_to_size(box.vertices, box.faces, step)
    return trimesh.Trimesh(v, f)


def _down(h: float = 0.5) -> np.ndarray:
    return look_at(np.array([0.0, 0.0, h]), np.zeros(3), np.array([0.0, 1.0, 0.0]))


def test_a_translation_moves_every_pixel_by_its_lateral_part() -> None:
    # parallel to the plane, a translation t moves each hit point by t exactly; the
    # component along the view axis moves a pixel at angle a off-axis by t_z * tan(a)
    s = mapping_sensitivity(_plane(), _down()[None], CAM, 2e-3, 0.0, draws=8, seed=1)
    d = s.displacement_m
    assert d.min() >= 0 and d.max() <= 2e-3 * np.sqrt(1 + max(CAM.tan_half_fov) ** 2) * 1.5
    assert np.median(d) == pytest.approx(2e-3, rel=0.35)


def test_a_rotation_moves_the_centre_pixel_by_range_times_angle() -> None:
    mesh = _plane()
    poses = _down()[None]
    s = mapping_sensitivity(mesh, poses, CAM, 0.0, np.deg2rad(0.1), draws=8, stride=4, seed=2)
    # the angle is about a random axis: its in-plane part moves points by r*theta*(1+tan^2)
    r_theta = 0.5 * np.deg2rad(0.1)
    assert r_theta * 0.3 < np.median(s.displacement_m) < r_theta * 1.5
    # the analytic bound of the chosen view holds the Monte-Carlo distribution
    fv = np.zeros(len(mesh.faces), dtype=np.int64)
    u = face_mapping_uncertainty(mesh, poses, fv, 0.0, np.deg2rad(0.1))
    centre = np.argmin(np.linalg.norm(mesh.triangles_center[:, :2], axis=1))
    assert u[centre] == pytest.approx(r_theta, rel=5e-3)  # nearest face centre ~2 cm off-axis
    assert np.percentile(s.displacement_m, 95) <= 1.5 * np.nanmax(
        u[np.abs(mesh.triangles_center[:, 0]) < 0.2]
    )


def test_zero_error_moves_nothing() -> None:
    s = mapping_sensitivity(_plane(), _down()[None], CAM, 0.0, 0.0, draws=1)
    assert s.displacement_m.size > 0 and s.displacement_m.max() == 0.0
    assert s.face_changed_fraction == 0.0


def test_value_uncertainty_is_the_gradient_times_the_displacement() -> None:
    mesh = _plane(size=1.0, step=0.05)
    x = mesh.triangles_center[:, 0]
    values = 2.0 + 0.5 * x  # thickness ramp 0.5 mm per m, in mm
    disp = np.full(len(x), 1e-3)
    u = face_value_uncertainty(mesh, values, disp)
    # steepest neighbour slope is at least the ramp's and at most sqrt(2)+ (diagonal pairs)
    interior = np.abs(x) < 0.4
    assert np.all(u[interior] >= 0.5 * 1e-3 * 0.85)  # neighbours off the ramp direction
    assert np.all(u[interior] <= 0.5 * 1e-3 * 1.5)
    step = np.where(x > 0, 3.0, 2.0)  # a wall-thickness step of 1 mm at x = 0
    u = face_value_uncertainty(mesh, step, np.full(len(x), 1.0))
    assert u.max() == pytest.approx(1.0)  # capped by the jump
    assert np.all(u[np.abs(x) > 0.2] == 0.0)


def test_bad_inputs_are_refused() -> None:
    mesh = _plane(size=0.5, step=0.1)
    with pytest.raises(CalibrationError, match="face_view"):
        face_mapping_uncertainty(mesh, _down()[None], np.zeros(3, dtype=np.int64), 0.0, 0.0)
    with pytest.raises(CalibrationError, match=">= 0"):
        mapping_sensitivity(mesh, _down()[None], CAM, -1.0, 0.0)
