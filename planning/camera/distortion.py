"""OpenCV's Brown-Conrady lens distortion on normalised image coordinates, and its inverse.

``distort`` is OpenCV's forward model (``cv2.projectPoints`` with ``(k1, k2, p1, p2, k3)``);
``undistort`` inverts it by Newton's method on the 2 x 2 Jacobian (OpenCV's
``undistortPoints`` uses a fixed-point iteration that stalls at strong barrel distortion near
the corners; Newton converges quadratically and reaches ~1e-15 in a few steps).
"""

from __future__ import annotations

import numpy as np

__all__ = ["distort", "undistort"]

Coefficients = tuple[float, float, float, float, float]


def distort(xy: np.ndarray, coeffs: Coefficients | np.ndarray) -> np.ndarray:
    """Distorted normalised coordinates of ideal ones.

    Parameters
    ----------
    xy : (n, 2) float64, ideal normalised coordinates (x/z, y/z).
    coeffs : (5,) OpenCV order (k1, k2, p1, p2, k3).

    Returns
    -------
    (n, 2) float64 distorted normalised coordinates.
    """
    k1, k2, p1, p2, k3 = (float(c) for c in coeffs)
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.column_stack([xd, yd])


def _jacobian(
    x: np.ndarray, y: np.ndarray, coeffs: Coefficients
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    k1, k2, p1, p2, k3 = coeffs
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
    dxx = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x
    dxy = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y
    dyx = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y
    dyy = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x
    return dxx, dxy, dyx, dyy


def undistort(
    xy_distorted: np.ndarray,
    coeffs: Coefficients | np.ndarray,
    *,
    iterations: int = 20,
    tol: float = 1e-14,
) -> np.ndarray:
    """Ideal normalised coordinates whose distortion is ``xy_distorted`` (Newton's method).

    Parameters
    ----------
    xy_distorted : (n, 2) float64, distorted normalised coordinates.
    coeffs : (5,) OpenCV order (k1, k2, p1, p2, k3).
    iterations, tol : Newton steps at most, and the max step (normalised units) to stop at.

    Returns
    -------
    (n, 2) float64 ideal normalised coordinates.
    """
    c: Coefficients = tuple(float(v) for v in coeffs)  # type: ignore[assignment]
    target = np.asarray(xy_distorted, dtype=np.float64)
    xy = target.copy()
    for _ in range(iterations):
        res = distort(xy, c) - target
        a, b, cc, d = _jacobian(xy[:, 0], xy[:, 1], c)
        det = a * d - b * cc
        det = np.where(np.abs(det) < 1e-12, 1e-12, det)
        step = np.column_stack([(d * res[:, 0] - b * res[:, 1]), (a * res[:, 1] - cc * res[:, 0])])
        step /= det[:, None]
        xy -= step
        if float(np.abs(step).max(initial=0.0)) < tol:
            break
    return xy
