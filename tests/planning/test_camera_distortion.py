"""Lens distortion of the camera model: OpenCV as the oracle, zero-distortion identity."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import trimesh
from pydantic import ValidationError

from api_schemas.coverage import VisibilityOptionsModel
from planning.camera import Camera, look_at
from planning.camera.distortion import distort, undistort
from planning.export.glb import frustum_segments
from planning.visibility import compute_visibility
from thermal.mapping import CameraView, map_to_mesh

DIST = (-0.32, 0.12, 0.0015, -0.0008, -0.02)  # strong barrel of a wide uncooled lens


def _distorted_camera() -> Camera:
    return Camera(distortion=DIST, principal_point_px=(318.4, 259.1), aspect_ratio=1.002)


def test_projection_matches_opencv_project_points() -> None:
    cam = _distorted_camera()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.2, 0.2, (200, 2)), rng.uniform(0.3, 0.8, 200)])
    uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.intrinsics, np.array(DIST))
    np.testing.assert_allclose(cam.project(pts), uv.reshape(-1, 2), atol=1e-9)


def test_pixel_rays_invert_the_projection_at_the_corners() -> None:
    cam = _distorted_camera()
    uv = np.array([[0.0, 0.0], [640.0, 512.0], [0.0, 512.0], [320.0, 10.0], [317.0, 250.0]])
    rays = cam.pixel_rays(uv)
    np.testing.assert_allclose(cam.project(rays * 0.5), uv, atol=1e-9)


def test_undistort_inverts_distort() -> None:
    rng = np.random.default_rng(1)
    xy = rng.uniform(-0.5, 0.5, (500, 2))
    np.testing.assert_allclose(undistort(distort(xy, DIST), DIST), xy, atol=1e-12)


def test_zero_distortion_is_bit_identical_to_the_pinhole() -> None:
    ideal, explicit = Camera(), Camera(principal_point_px=(320.0, 256.0))
    assert ideal.is_ideal and explicit.is_ideal
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(-0.3, 0.3, (300, 2)), rng.uniform(0.2, 0.9, 300)])
    f = ideal.focal_px
    pinhole = np.column_stack(
        [f * pts[:, 0] / pts[:, 2] + 320.0, f * pts[:, 1] / pts[:, 2] + 256.0]
    )
    assert np.array_equal(ideal.project(pts), pinhole)
    assert np.array_equal(explicit.project(pts), pinhole)
    assert ideal.tan_half_fov == (640 / (2 * f), 512 / (2 * f))
    assert np.array_equal(ideal.intrinsics, np.array([[f, 0, 320.0], [0, f, 256.0], [0, 0, 1.0]]))


def test_in_view_follows_the_distorted_sensor_border() -> None:
    cam = _distorted_camera()
    # pixels just inside / outside the border, back-projected to 0.5 m
    uv = np.array([[1.0, 256.0], [-1.0, 256.0], [639.0, 5.0], [641.0, 5.0], [320.0, 511.0]])
    pts = cam.pixel_rays(uv) * 0.5
    assert cam.in_view(pts).tolist() == [True, False, True, False, True]
    # barrel distortion: the pinhole frustum of the ideal camera is too narrow at the corner
    tx, ty = cam.tan_half_fov
    ideal = Camera()
    assert tx > ideal.tan_half_fov[0] and ty > ideal.tan_half_fov[1]


def test_bad_distortion_is_refused() -> None:
    with pytest.raises(ValidationError, match="distortion"):
        Camera(distortion=(0.1, 0.0, 0.0))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="distortion"):
        Camera(distortion=(float("nan"), 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValidationError, match="aspect_ratio"):
        Camera(aspect_ratio=0.0)


def test_from_intrinsics_round_trips_k() -> None:
    cam = _distorted_camera()
    again = Camera.from_intrinsics(cam.intrinsics, DIST)
    np.testing.assert_allclose(again.intrinsics, cam.intrinsics, rtol=1e-12)
    assert again.distortion == DIST


def _plane() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=(0.6, 0.5, 0.01))


def test_visibility_of_a_distorted_camera_uses_the_distorted_border() -> None:
    mesh = _plane()
    sub = trimesh.Trimesh(*trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, 0.01))
    pts = sub.triangles_center[sub.face_normals[:, 2] > 0.9]
    nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    pose = look_at(np.array([0.0, 0.0, 0.505]), np.zeros(3), np.array([0.0, 1.0, 0.0]))
    for cam in (Camera(), _distorted_camera()):
        vis = compute_visibility(mesh, pose[None], cam, points=pts, normals=nrm)
        seen = vis.emissivity[:, 0].toarray().ravel() > 0
        pc = (pts - pose[:3, 3]) @ pose[:3, :3]
        np.testing.assert_array_equal(seen, cam.in_view(pc))
    # the ideal camera keeps the compiled path: it reports no per-stage frustum counter
    fast = compute_visibility(mesh, pose[None], Camera(), points=pts, normals=nrm)
    slow = compute_visibility(mesh, pose[None], _distorted_camera(), points=pts, normals=nrm)
    assert "frustum_depth" not in fast.counts and "frustum_depth" in slow.counts
    ref = compute_visibility(
        mesh, pose[None], Camera(), points=pts, normals=nrm,
        options=VisibilityOptionsModel(use_compiled=False),
    )  # fmt: skip
    np.testing.assert_array_equal(ref.emissivity.indices, fast.emissivity.indices)


def test_mapping_with_pixel_rays_matches_the_pinhole_default() -> None:
    cam = Camera(width_px=64, height_px=48, pixel_pitch_m=17e-6 * 10)
    box = _plane()
    mesh = trimesh.Trimesh(*trimesh.remesh.subdivide_to_size(box.vertices, box.faces, 0.02))
    pose = look_at(np.array([0.0, 0.0, 0.5]), np.zeros(3), np.array([0.0, 1.0, 0.0]))
    values = np.arange(64 * 48, dtype=float).reshape(48, 64)
    K = cam.intrinsics.copy()
    K[0, 2] -= 0.5  # mapping's pixel (row i, col j) sits at u = j, v = i
    K[1, 2] -= 0.5
    shifted = Camera(
        width_px=64, height_px=48, pixel_pitch_m=17e-6 * 10, principal_point_px=(31.5, 23.5)
    )
    a = map_to_mesh(mesh, [CameraView(K, pose, values)])
    b = map_to_mesh(mesh, [CameraView(K, pose, values, pixel_rays=shifted.pixel_rays)])
    np.testing.assert_array_equal(a.face_view, b.face_view)
    np.testing.assert_allclose(a.face_values, b.face_values, equal_nan=True)
    # with distortion the same pixels land elsewhere: barrel pulls the image inwards
    dist = Camera(
        width_px=64, height_px=48, pixel_pitch_m=17e-6 * 10, principal_point_px=(31.5, 23.5),
        distortion=DIST,
    )  # fmt: skip
    c = map_to_mesh(mesh, [CameraView(K, pose, values, pixel_rays=dist.pixel_rays)])
    assert (c.face_view >= 0).sum() > (a.face_view >= 0).sum()


def test_the_drawn_frustum_ends_at_the_distorted_image_corners() -> None:
    cam = _distorted_camera()
    corners = frustum_segments(np.eye(4), cam, 0.5)[:4, 1]  # apex -> corner segments
    assert np.allclose(corners[:, 2], 0.5)
    np.testing.assert_allclose(
        cam.project(corners), [[0, 0], [640, 0], [640, 512], [0, 512]], atol=1e-9
    )
