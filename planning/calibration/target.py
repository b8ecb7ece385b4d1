"""Planar calibration targets: the pattern's points, and images rendered through a camera.

The target frame has its origin on the first pattern point, x along a row, y down the
columns, z into the board (OpenCV's convention for ``calibrateCamera`` object points).
``render_target`` ray-traces a target seen through a (distorted) ``Camera`` with
supersampling and sensor noise: the synthetic truth of the calibration tests and benchmark.
"""

from __future__ import annotations

import numpy as np

from api_schemas.kinds.calibration import CalibrationPatternModel
from planning.camera import Camera

__all__ = ["pattern_points", "render_target", "render_targets", "sample_rays"]


def pattern_points(pattern: CalibrationPatternModel) -> np.ndarray:
    """(rows * columns, 3) float64 object points (m, target frame) in OpenCV's order.

    Checkerboard and symmetric circles: row by row, ``x = i * spacing``; asymmetric circles
    (OpenCV's layout): ``x = (2 i + j % 2) * spacing``, ``y = j * spacing``.
    """
    s = pattern.spacing_m
    j, i = np.mgrid[0 : pattern.rows, 0 : pattern.columns]
    if pattern.kind == "asymmetric_circles":
        x, y = (2 * i + j % 2) * s, j * s
    else:
        x, y = i * s, j * s
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)]).astype(np.float64)


def _albedo(xy: np.ndarray, pattern: CalibrationPatternModel) -> np.ndarray:
    """Target brightness in [0, 1] at target-frame points (n, 2), m."""
    s = pattern.spacing_m
    x, y = xy[:, 0], xy[:, 1]
    if pattern.kind == "checkerboard":
        # (columns + 1) x (rows + 1) squares around the inner corners, one white square margin
        inside = (x >= -s) & (x <= pattern.columns * s) & (y >= -s) & (y <= pattern.rows * s)
        board = (x >= -2 * s) & (x <= (pattern.columns + 1) * s)
        board &= (y >= -2 * s) & (y <= (pattern.rows + 1) * s)
        dark = ((np.floor(x / s) + np.floor(y / s)) % 2 == 0) & inside
        return np.where(board, np.where(dark, 0.1, 0.9), 0.5)
    pts = pattern_points(pattern)[:, :2]
    radius = 0.3 * s
    lo, hi = pts.min(axis=0) - 1.5 * s, pts.max(axis=0) + 1.5 * s
    board = (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])
    # nearest centre on the lattice: the grid is regular, so a rounded index finds it
    step = 2 * s if pattern.kind == "asymmetric_circles" else s
    dark = np.zeros(len(x), dtype=bool)
    for dy in (0.0, s) if pattern.kind == "asymmetric_circles" else (0.0,):
        ci = np.round((x - dy) / step) * step + dy
        cj = np.round(y / s) * s
        dark |= (ci - x) ** 2 + (cj - y) ** 2 <= radius**2
    in_grid = (x >= -radius) & (x <= pts[:, 0].max() + radius)
    in_grid &= (y >= -radius) & (y <= pts[:, 1].max() + radius)
    return np.where(board, np.where(dark & in_grid, 0.1, 0.9), 0.5)


def sample_rays(camera: Camera, supersample: int = 4) -> np.ndarray:
    """(h * w * n * n, 3) float64 optical-frame rays of the sub-pixel samples, z = 1.

    Pixel (row i, column j) covers ``j <= u <= j + 1``, ``i <= v <= i + 1`` of the camera's
    sensor coordinates (``Camera.project``; OpenCV puts that pixel's centre at (j, i)); its
    ``n x n`` samples sit at the centres of an even sub-grid.
    """
    h, w, n = camera.height_px, camera.width_px, int(supersample)
    offs = (np.arange(n) + 0.5) / n - 0.5
    v, u = np.mgrid[0:h, 0:w]
    shape = (h, w, n, n)
    su = np.broadcast_to(u[..., None, None] + 0.5 + offs[None, None, None, :], shape).ravel()
    sv = np.broadcast_to(v[..., None, None] + 0.5 + offs[None, None, :, None], shape).ravel()
    return camera.pixel_rays(np.column_stack([su, sv]))


def render_target(
    camera: Camera,
    camera_from_target: np.ndarray,
    pattern: CalibrationPatternModel,
    *,
    noise: float = 0.01,
    supersample: int = 4,
    seed: int = 0,
    rays: np.ndarray | None = None,
) -> np.ndarray:
    """8-bit image of the target seen by ``camera`` (pixel layout of ``sample_rays``).

    Parameters
    ----------
    camera : the camera, with its distortion.
    camera_from_target : (4, 4) float64 target pose in the optical frame, m.
    pattern : the target's layout.
    noise : standard deviation of the additive sensor noise, in units of full scale.
    supersample : sub-pixel samples per axis (area integration of the pixel).
    seed : noise seed.
    rays : ``sample_rays(camera, supersample)`` when rendering many views of one camera.

    Returns
    -------
    (height_px, width_px) uint8.
    """
    h, w, n = camera.height_px, camera.width_px, int(supersample)
    r = sample_rays(camera, n) if rays is None else rays
    T = np.asarray(camera_from_target, dtype=np.float64)
    R, t = T[:3, :3], T[:3, 3]
    normal = R[:, 2]
    denom = r @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = (t @ normal) / denom
    hit = np.isfinite(depth) & (depth > 0)
    depth = np.where(hit, depth, 0.0)
    # target-frame x, y of the hit: R^T (depth * ray - t), two columns only
    x = depth * (r @ R[:, 0]) - t @ R[:, 0]
    y = depth * (r @ R[:, 1]) - t @ R[:, 1]
    value = np.where(hit, _albedo(np.column_stack([x, y]), pattern), 0.5)
    img = value.reshape(h, w, n * n).mean(axis=2)
    rng = np.random.default_rng(seed)
    img = img + rng.normal(0.0, noise, img.shape)
    return np.clip(np.round(img * 255.0), 0, 255).astype(np.uint8)


def render_targets(
    camera: Camera,
    camera_from_target: np.ndarray,
    pattern: CalibrationPatternModel,
    *,
    noise: float = 0.01,
    supersample: int = 4,
    seed: int = 0,
) -> list[np.ndarray]:
    """``render_target`` for each of (n, 4, 4) poses (rays traced once; view k seeded
    ``seed + k``)."""
    rays = sample_rays(camera, supersample)
    return [
        render_target(
            camera, T, pattern, noise=noise, supersample=supersample, seed=seed + k, rays=rays
        )
        for k, T in enumerate(np.asarray(camera_from_target, dtype=np.float64).reshape(-1, 4, 4))
    ]
