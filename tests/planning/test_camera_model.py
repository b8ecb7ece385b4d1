"""Camera and lamp models against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from planning.camera import Camera, Lamp, look_at, roll_about_axis


def test_default_intrinsics_and_field_of_view() -> None:
    cam = Camera()
    f = 12e-3 / 17e-6
    assert cam.focal_px == pytest.approx(f)
    np.testing.assert_allclose(cam.intrinsics, [[f, 0, 320], [0, f, 256], [0, 0, 1]])
    w, h = cam.field_of_view_m(0.5)
    assert w == pytest.approx(0.5 * 640 * 17e-6 / 12e-3)
    assert h == pytest.approx(0.5 * 512 * 17e-6 / 12e-3)


def test_projection_of_frustum_corner_hits_the_sensor_corner() -> None:
    cam = Camera()
    w, h = cam.field_of_view_m(0.5)
    uv = cam.project(np.array([[w / 2, h / 2, 0.5], [0.0, 0.0, 0.7]]))
    np.testing.assert_allclose(uv, [[640, 512], [320, 256]], atol=1e-9)


def test_in_view_respects_depth_band_and_frustum() -> None:
    cam = Camera()
    tx, _ = cam.tan_half_fov
    pts = np.array(
        [
            [0, 0, 0.5],  # centre
            [0, 0, 0.29],  # too close
            [0, 0, 0.81],  # too far
            [tx * 0.5 * 0.99, 0, 0.5],  # just inside the right edge
            [tx * 0.5 * 1.01, 0, 0.5],  # just outside
            [0, 0, -0.5],  # behind
        ]
    )
    assert cam.in_view(pts).tolist() == [True, False, False, True, False, False]


def test_pixel_footprint_slant_correction() -> None:
    cam = Camera()
    fp = cam.pixel_footprint_m(np.array([0.5, 0.5]), np.array([1.0, 0.5]))
    np.testing.assert_allclose(fp, [0.5 * 17e-6 / 12e-3, 2 * 0.5 * 17e-6 / 12e-3])


def test_bad_standoffs_are_rejected() -> None:
    with pytest.raises(ValidationError, match="standoff"):
        Camera(min_standoff_m=0.6, ideal_standoff_m=0.5)


def test_look_at_builds_right_handed_optical_frame() -> None:
    eye = np.array([1.0, 2.0, 3.0])
    target = np.array([1.5, 2.0, 2.0])
    T = look_at(eye, target)
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    z = (target - eye) / np.linalg.norm(target - eye)
    np.testing.assert_allclose(R[:, 2], z, atol=1e-12)
    assert R[:, 1] @ np.array([0, 0, 1.0]) < 0  # image up (-y) leans to world up
    # straight down: falls back to a valid frame
    Td = look_at(np.array([0, 0, 1.0]), np.zeros(3))
    np.testing.assert_allclose(Td[:3, 2], [0, 0, -1], atol=1e-12)
    Tr = roll_about_axis(T, 0.3)
    np.testing.assert_allclose(Tr[:3, 2], T[:3, 2], atol=1e-12)
    assert Tr[:3, 0] @ T[:3, 0] == pytest.approx(np.cos(0.3))


def test_lamp_irradiance_inverse_square_and_footprint() -> None:
    lamp = Lamp()
    facing = np.array([[0, 0, -1.0]] * 3)
    pts = np.array([[0, 0, 0.5], [0, 0, 1.0], [0.5 * np.tan(lamp.sigma_along_rad), 0, 0.5]])
    e = lamp.relative_irradiance(pts, facing)
    assert e[0] == pytest.approx(1.0)
    assert e[1] == pytest.approx(0.25)
    # one sigma off-axis along the tube: exp(-1/2), distance and obliquity factors by hand
    d = np.linalg.norm(pts[2])
    assert e[2] == pytest.approx(np.exp(-0.5) * (0.5 / d) ** 2 * (0.5 / d))
    # across the tube the footprint is narrower
    across = lamp.relative_irradiance(np.array([[0, 0.1, 0.5]]), facing[:1])
    along = lamp.relative_irradiance(np.array([[0.1, 0, 0.5]]), facing[:1])
    assert across[0] < along[0]
    assert lamp.peak_irradiance_w_m2 > 0


def test_camera_is_the_api_model() -> None:
    """One definition: the API's camera becomes a Camera with the same fields, and a Camera
    goes into a request as it is (its JSON is the model's)."""
    from api_schemas.camera import CameraModel
    from api_schemas.coverage import CoverageOptionsModel

    model = CameraModel(focal_length_m=0.025, distortion=(-0.1, 0.01, 0.0, 0.0, 0.0))
    cam = Camera.from_schema(model)
    assert isinstance(cam, CameraModel) and cam.model_dump() == model.model_dump()
    assert cam.focal_px == pytest.approx(0.025 / 17e-6)
    opts = CoverageOptionsModel(camera=cam)
    assert CoverageOptionsModel.model_validate_json(opts.model_dump_json()).camera == model
    assert Camera.from_schema(cam) is cam
