"""Camera intrinsics from images of a planar target (OpenCV detection and ``calibrateCamera``).

``detect_pattern`` finds the pattern's points in one image (checkerboard: the sector-based
``findChessboardCorners`` + ``cornerSubPix``, falling back to ``findChessboardCornersSB``;
circle grids: ``findCirclesGrid``); ``calibrate_from_points`` fits the pinhole matrix and the
(k1, k2, p1, p2[, k3]) distortion; ``calibrate_camera`` chains both over a set of images.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from api_schemas.kinds.calibration import (
    CalibrationPatternModel,
    CameraCalibrationOptionsModel,
    CameraIntrinsicsModel,
)
from planning.calibration.errors import CalibrationError
from planning.calibration.target import pattern_points
from planning.camera import Camera

__all__ = ["calibrate_camera", "calibrate_from_points", "camera_from_intrinsics", "detect_pattern"]


def _gray(image: np.ndarray) -> np.ndarray:
    """8-bit single channel of an image (any bit depth: rescaled min..max, as IR frames are)."""
    img = np.asarray(image)
    if img.ndim == 3:
        img = img.mean(axis=2)
    if img.dtype == np.uint8:
        return img
    lo, hi = float(np.nanmin(img)), float(np.nanmax(img))
    scale = 255.0 / (hi - lo) if hi > lo else 0.0
    return np.clip((np.nan_to_num(img, nan=lo) - lo) * scale, 0, 255).astype(np.uint8)


def detect_pattern(image: np.ndarray, pattern: CalibrationPatternModel) -> np.ndarray | None:
    """The pattern's points in ``image`` or None when the whole pattern is not found.

    Parameters
    ----------
    image : (h, w) or (h, w, c) array, any dtype (IR frames are rescaled to 8 bit).
    pattern : the target's layout.

    Returns
    -------
    (rows * columns, 2) float64 pixel coordinates (u, v; pixel centres at integers) in the
    order of ``pattern_points``, or None.
    """
    import cv2

    gray = _gray(image)
    size = (pattern.columns, pattern.rows)
    if pattern.kind == "checkerboard":
        # The classic detector refined by cornerSubPix is the more accurate on smooth,
        # low-resolution (IR) images: on the synthetic 320 x 256 views of the tests it gives
        # 0.09 px RMS against 0.13 px for the sector-based detector, and a 4x smaller focal
        # bias; the sector-based one is the fallback for blurred or unevenly heated targets.
        found, corners = cv2.findChessboardCorners(
            gray, size, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        )
        if found:
            crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
            corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), crit)
        else:
            found, corners = cv2.findChessboardCornersSB(
                gray, size, flags=cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_ACCURACY
            )
            if not found:
                return None
    else:
        flags = (
            cv2.CALIB_CB_ASYMMETRIC_GRID
            if pattern.kind == "asymmetric_circles"
            else cv2.CALIB_CB_SYMMETRIC_GRID
        )
        found, corners = cv2.findCirclesGrid(gray, size, flags=flags)
        if not found:
            return None
    pts = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
    return _canonical_order(pts, pattern)


def _canonical_order(pts: np.ndarray, pattern: CalibrationPatternModel) -> np.ndarray:
    """OpenCV may return a symmetric pattern rotated by 180 deg; start it at the corner
    nearer the image's top-left so that the target frame is the same in every view."""
    if pattern.kind == "asymmetric_circles":
        return pts
    if np.sum(pts[0]) > np.sum(pts[-1]):
        return pts[::-1].copy()
    return pts


def _checked_views(
    image_points: Sequence[np.ndarray], options: CameraCalibrationOptionsModel
) -> list[np.ndarray]:
    """The views as (rows * columns, 2) float64, refused when a view or the count is wrong."""
    n_pts = options.pattern.rows * options.pattern.columns
    views = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in image_points]
    for k, v in enumerate(views):
        if v.shape != (n_pts, 2) or not np.all(np.isfinite(v)):
            raise CalibrationError(
                f"image_points[{k}]: expected {n_pts} finite (u, v) points for a "
                f"{options.pattern.columns} x {options.pattern.rows} pattern, got {v.shape}"
            )
    if len(views) < options.min_views:
        raise CalibrationError(
            f"target found in {len(views)} views; need at least min_views={options.min_views}"
        )
    return views


def _per_view_fit(
    obj: np.ndarray,
    views: Sequence[np.ndarray],
    rvecs: Sequence[np.ndarray],
    tvecs: Sequence[np.ndarray],
    K: np.ndarray,
    d5: np.ndarray,
) -> tuple[list[float], list[list[list[float]]]]:
    """Per view: RMS reprojection error (px) and the target pose camera_from_target (4 x 4)."""
    import cv2

    per_view, poses = [], []
    for v, rv, tv in zip(views, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(obj, rv, tv, K, d5)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - v) ** 2, axis=1)))))
        T = np.eye(4)
        T[:3, :3] = cv2.Rodrigues(rv)[0]
        T[:3, 3] = np.asarray(tv).ravel()
        poses.append(T.tolist())
    return per_view, poses


def calibrate_from_points(
    image_points: Sequence[np.ndarray],
    image_size: tuple[int, int],
    options: CameraCalibrationOptionsModel = CameraCalibrationOptionsModel(),
    used_views: Sequence[int] | None = None,
) -> CameraIntrinsicsModel:
    """Intrinsics from the detected pattern points of several views.

    Parameters
    ----------
    image_points : per view (rows * columns, 2) float64 pixel coordinates.
    image_size : (width_px, height_px).
    options : pattern, pixel pitch, k3 handling, minimum view count.
    used_views : indices of these views among the caller's inputs (default 0..n-1).
    """
    import cv2

    views = _checked_views(image_points, options)
    obj = pattern_points(options.pattern).astype(np.float32)
    w, h = image_size
    flags = cv2.CALIB_FIX_K3 if options.fix_k3 else 0
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 200, 1e-12)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        [obj] * len(views),
        [v.astype(np.float32) for v in views],
        (int(w), int(h)),
        None,
        None,
        flags=flags,
        criteria=crit,
    )
    dist = np.asarray(dist, dtype=np.float64).ravel()
    d5 = np.zeros(5)
    d5[: min(5, dist.size)] = dist[:5]
    per_view, poses = _per_view_fit(obj.astype(np.float64), views, rvecs, tvecs, K, d5)
    return CameraIntrinsicsModel(
        width_px=int(w),
        height_px=int(h),
        fx_px=float(K[0, 0]),
        fy_px=float(K[1, 1]),
        cx_px=float(K[0, 2]),
        cy_px=float(K[1, 2]),
        focal_length_m=float(K[0, 0]) * options.pixel_pitch_m,
        distortion=(float(d5[0]), float(d5[1]), float(d5[2]), float(d5[3]), float(d5[4])),
        rms_px=float(rms),
        per_view_rms_px=per_view,
        used_views=list(used_views) if used_views is not None else list(range(len(views))),
        camera_from_target=poses,
    )


def calibrate_camera(
    images: Sequence[np.ndarray],
    options: CameraCalibrationOptionsModel = CameraCalibrationOptionsModel(),
) -> CameraIntrinsicsModel:
    """Detect the target in every image and calibrate from the views where it was found.

    Parameters
    ----------
    images : (h, w) arrays of one size (8-bit or raw IR counts).
    options : pattern, pixel pitch, k3 handling, minimum view count.
    """
    if not images:
        raise CalibrationError("images: give at least one image of the target")
    shape = np.asarray(images[0]).shape[:2]
    found, used = [], []
    for k, img in enumerate(images):
        if np.asarray(img).shape[:2] != shape:
            raise CalibrationError(
                f"images[{k}] is {np.asarray(img).shape[:2]}, the first image is {shape}: "
                "every image must come from the same camera"
            )
        pts = detect_pattern(img, options.pattern)
        if pts is not None:
            found.append(pts)
            used.append(k)
    return calibrate_from_points(found, (int(shape[1]), int(shape[0])), options, used)


def camera_from_intrinsics(intrinsics: CameraIntrinsicsModel, base: Camera | None = None) -> Camera:
    """The project's ``Camera`` with calibrated intrinsics (depth band and footprint limits
    from ``base``, default the paper's camera).

    OpenCV puts pixel centres at integer coordinates, the ``Camera`` at half-integers
    (its sensor spans 0..w): the principal point moves by half a pixel.
    """
    b = base or Camera()
    K = np.array(
        [
            [intrinsics.fx_px, 0.0, intrinsics.cx_px + 0.5],
            [0.0, intrinsics.fy_px, intrinsics.cy_px + 0.5],
            [0.0, 0.0, 1.0],
        ]
    )
    return Camera.from_intrinsics(
        K,
        intrinsics.distortion,
        width_px=intrinsics.width_px,
        height_px=intrinsics.height_px,
        pixel_pitch_m=intrinsics.focal_length_m / intrinsics.fx_px,
        min_standoff_m=b.min_standoff_m,
        max_standoff_m=b.max_standoff_m,
        ideal_standoff_m=b.ideal_standoff_m,
        max_pixel_footprint_m=b.max_pixel_footprint_m,
    )
