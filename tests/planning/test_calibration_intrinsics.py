"""Camera intrinsics from synthetic target images rendered through a known distorted camera."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from api_schemas.kinds.calibration import CalibrationPatternModel, CameraCalibrationOptionsModel
from planning.calibration import (
    CalibrationError,
    calibrate_camera,
    calibrate_from_points,
    camera_from_intrinsics,
    detect_pattern,
    pattern_points,
    render_targets,
)
from planning.camera import Camera

# Half the paper's resolution at the same field of view (keeps the ray tracing fast), with a
# strong barrel distortion, an off-centre principal point and non-square pixels.
TRUTH = Camera(
    width_px=320,
    height_px=256,
    pixel_pitch_m=34e-6,
    distortion=(-0.25, 0.08, 0.001, -0.0005, 0.0),
    principal_point_px=(158.4, 131.1),
    aspect_ratio=1.0015,
)


def _views(pattern: CalibrationPatternModel, n: int = 12, seed: int = 0) -> np.ndarray:
    """Target poses tilted up to 30 deg, spread over the image at 0.4..0.55 m."""
    rng = np.random.default_rng(seed)
    centre = pattern_points(pattern).mean(axis=0)
    poses = []
    for _ in range(n):
        R = Rotation.from_euler("xyz", rng.uniform([-30, -30, -20], [30, 30, 20]), degrees=True)
        z = rng.uniform(0.4, 0.55)
        T = np.eye(4)
        T[:3, :3] = R.as_matrix()
        T[:3, 3] = [rng.uniform(-0.12, 0.12) * z / 0.5, rng.uniform(-0.09, 0.09) * z / 0.5, z]
        T[:3, 3] -= T[:3, :3] @ centre
        poses.append(T)
    return np.array(poses)


PATTERNS = {
    "checkerboard": CalibrationPatternModel(kind="checkerboard", columns=9, rows=6),
    "circles": CalibrationPatternModel(kind="circles", columns=9, rows=6),
}


@pytest.fixture(scope="module", params=sorted(PATTERNS))
def rendered(request):
    pattern = PATTERNS[request.param]
    poses = _views(pattern)
    return pattern, poses, render_targets(TRUTH, poses, pattern, noise=0.01, supersample=3)


@pytest.mark.slow
def test_intrinsics_recovered_within_half_a_percent(rendered) -> None:
    pattern, poses, images = rendered
    res = calibrate_camera(
        images, CameraCalibrationOptionsModel(pattern=pattern, pixel_pitch_m=34e-6)
    )
    assert len(res.used_views) >= 10
    assert res.fx_px == pytest.approx(TRUTH.focal_px, rel=5e-3)
    assert res.fy_px == pytest.approx(TRUTH.focal_px * TRUTH.aspect_ratio, rel=5e-3)
    assert res.rms_px < 0.3
    cam = camera_from_intrinsics(res, TRUTH)
    assert cam.focal_length_m == pytest.approx(TRUTH.focal_length_m, rel=5e-3)
    np.testing.assert_allclose(cam.principal_point, TRUTH.principal_point, atol=2.0)
    assert cam.distortion[0] == pytest.approx(TRUTH.distortion[0], abs=0.02)
    # the calibrated camera reprojects the truth's pixels to within half a pixel where the
    # views put target points (the outer 10 % of the image is extrapolation)
    grid = np.stack(np.meshgrid(np.linspace(32, 288, 12), np.linspace(26, 230, 10)), -1)
    uv = grid.reshape(-1, 2)
    assert np.abs(cam.project(TRUTH.pixel_rays(uv)) - uv).max() < 0.5
    # target poses per view: the truth's, within a few mm
    for k, T in zip(res.used_views, res.camera_from_target, strict=True):
        assert np.linalg.norm(np.array(T)[:3, 3] - poses[k][:3, 3]) < 5e-3


def test_detection_matches_the_projected_pattern_points() -> None:
    pattern = PATTERNS["checkerboard"]
    poses = _views(pattern, n=1, seed=3)
    (img,) = render_targets(TRUTH, poses, pattern, noise=0.0, supersample=3)
    found = detect_pattern(img, pattern)
    assert found is not None
    pts = pattern_points(pattern)
    truth = TRUTH.project(pts @ poses[0][:3, :3].T + poses[0][:3, 3]) - 0.5  # OpenCV centres
    assert np.abs(found - truth).max() < 0.3
    assert detect_pattern(np.full((256, 320), 128, np.uint8), pattern) is None


def test_too_few_views_and_bad_points_are_refused() -> None:
    opts = CameraCalibrationOptionsModel()
    with pytest.raises(CalibrationError, match="min_views"):
        calibrate_camera([np.zeros((64, 64), np.uint8)] * 3, opts)
    with pytest.raises(CalibrationError, match=r"image_points\[0\]"):
        calibrate_from_points([np.zeros((5, 2))] * 6, (640, 512), opts)
    with pytest.raises(CalibrationError, match=r"images\[1\]"):
        calibrate_camera([np.zeros((64, 64)), np.zeros((32, 32))], opts)
