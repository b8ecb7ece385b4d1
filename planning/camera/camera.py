"""Pinhole model of the thermal camera: intrinsics, distortion, frustum, depth band, footprint.

Distortion is OpenCV's Brown-Conrady model ``(k1, k2, p1, p2, k3)`` on normalised image
coordinates. With the defaults (zero distortion, principal point at the sensor centre, square
pixels) every method runs the plain pinhole formulas, bit for bit as before distortion existed.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from api_schemas.camera import CameraModel
from planning.camera.distortion import distort, undistort

__all__ = ["Camera"]


class Camera(CameraModel):
    """The camera model plus its behaviour: projection, pixel rays, frustum, footprint.

    The fields, their defaults and their validation are ``api_schemas.camera.CameraModel``'s
    (the paper's 640 x 512 px, 17 um, 12 mm camera, ideal pinhole); a ``Camera`` is a
    ``CameraModel``, so it goes into any request or result as it is.
    """

    @classmethod
    def from_schema(cls, model: CameraModel | None) -> Camera:
        """The camera of an API ``CameraModel`` (already a ``Camera``: returned as is; None:
        the default camera, the paper's)."""
        if model is None:
            return cls()
        if isinstance(model, Camera):
            return model
        return cls.model_validate(model, from_attributes=True)

    @classmethod
    def from_intrinsics(
        cls,
        K: np.ndarray,
        distortion: np.ndarray | tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0),
        *,
        width_px: int = 640,
        height_px: int = 512,
        pixel_pitch_m: float = 17e-6,
        **limits: float,
    ) -> Camera:
        """A camera from a calibrated (3, 3) ``K`` (px) and OpenCV ``distortion`` (5,).

        The focal length in metres is ``K[0, 0] * pixel_pitch_m``; ``limits`` are the depth
        band and footprint fields (``min_standoff_m``, ...), default the paper's.
        """
        K = np.asarray(K, dtype=np.float64)
        fx, fy = float(K[0, 0]), float(K[1, 1])
        d = np.zeros(5)
        dist = np.asarray(distortion, dtype=np.float64).ravel()
        d[: min(5, dist.size)] = dist[:5]
        return cls(
            width_px=width_px,
            height_px=height_px,
            pixel_pitch_m=pixel_pitch_m,
            focal_length_m=fx * pixel_pitch_m,
            distortion=(float(d[0]), float(d[1]), float(d[2]), float(d[3]), float(d[4])),
            principal_point_px=(float(K[0, 2]), float(K[1, 2])),
            aspect_ratio=fy / fx,
            **limits,
        )

    @property
    def is_ideal(self) -> bool:
        """True for a distortion-free pinhole centred on the sensor with square pixels: the
        fast paths (compiled visibility kernel, symmetric frustum) apply exactly."""
        centred = self.principal_point_px is None or self.principal_point_px == (
            self.width_px / 2.0,
            self.height_px / 2.0,
        )
        return centred and self.aspect_ratio == 1.0 and not any(self.distortion)

    @property
    def principal_point(self) -> tuple[float, float]:
        """(cx, cy) in pixels."""
        if self.principal_point_px is None:
            return self.width_px / 2.0, self.height_px / 2.0
        return self.principal_point_px

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        return self.focal_length_m / self.pixel_pitch_m

    @property
    def intrinsics(self) -> np.ndarray:
        """(3, 3) float64 pinhole matrix K (fx, fy, cx, cy in pixels)."""
        f = self.focal_px
        cx, cy = self.principal_point
        return np.array([[f, 0.0, cx], [0.0, f * self.aspect_ratio, cy], [0.0, 0.0, 1.0]])

    @property
    def tan_half_fov(self) -> tuple[float, float]:
        """Tangents of the horizontal and vertical half fields of view.

        For a non-ideal camera: the largest |x/z| and |y/z| over the undistorted sensor
        border, i.e. a symmetric frustum that contains every ray reaching the sensor.
        """
        if self.is_ideal:
            f = self.focal_px
            return self.width_px / (2.0 * f), self.height_px / (2.0 * f)
        return _bounding_tan_half_fov(self)

    def field_of_view_m(self, depth_m: float) -> tuple[float, float]:
        """Width and height (m) of the field of view on a plane at ``depth_m``."""
        tx, ty = self.tan_half_fov
        return 2.0 * tx * depth_m, 2.0 * ty * depth_m

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of points in the optical frame.

        Parameters
        ----------
        points_cam : (n, 3) float64, m, camera optical frame (z > 0 in front).

        Returns
        -------
        (n, 2) float64 pixel coordinates (u right, v down; principal point at (cx, cy)),
        through the lens distortion.
        """
        p = np.asarray(points_cam, dtype=np.float64)
        f = self.focal_px
        z = p[:, 2]
        if self.is_ideal:
            return np.column_stack(
                [f * p[:, 0] / z + self.width_px / 2.0, f * p[:, 1] / z + self.height_px / 2.0]
            )
        xd = distort(np.column_stack([p[:, 0] / z, p[:, 1] / z]), self.distortion)
        cx, cy = self.principal_point
        return np.column_stack([f * xd[:, 0] + cx, f * self.aspect_ratio * xd[:, 1] + cy])

    def pixel_rays(self, uv: np.ndarray) -> np.ndarray:
        """Rays (x, y, 1) in the optical frame through pixels ``uv``, lens distortion removed.

        Parameters
        ----------
        uv : (n, 2) float64 pixel coordinates.

        Returns
        -------
        (n, 3) float64 (not normalised; z = 1).
        """
        q = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        f = self.focal_px
        cx, cy = self.principal_point
        xd = np.column_stack([(q[:, 0] - cx) / f, (q[:, 1] - cy) / (f * self.aspect_ratio)])
        x = xd if not any(self.distortion) else undistort(xd, self.distortion)
        return np.column_stack([x, np.ones(len(x))])

    def in_view(self, points_cam: np.ndarray) -> np.ndarray:
        """(n,) bool: inside the frustum and the depth band (depth = optical-axis z, m).

        A non-ideal camera first applies the bounding frustum of ``tan_half_fov`` (outside
        it the distortion polynomial may fold far points back onto the sensor), then keeps
        the points whose distorted projection falls on the sensor.
        """
        p = np.asarray(points_cam, dtype=np.float64)
        z = p[:, 2]
        tx, ty = self.tan_half_fov
        ok = (
            (z >= self.min_standoff_m)
            & (z <= self.max_standoff_m)
            & (np.abs(p[:, 0]) <= tx * z)
            & (np.abs(p[:, 1]) <= ty * z)
        )
        if self.is_ideal or not ok.any():
            return ok
        idx = np.flatnonzero(ok)
        uv = self.project(p[idx])
        on = (uv[:, 0] >= 0) & (uv[:, 0] <= self.width_px)
        on &= (uv[:, 1] >= 0) & (uv[:, 1] <= self.height_px)
        ok[idx[~on]] = False
        return ok

    def pixel_footprint_m(self, range_m: np.ndarray, cos_incidence: np.ndarray) -> np.ndarray:
        """Slant pixel footprint on the surface (m): ``range * pitch / f / cos(incidence)``.

        Parameters
        ----------
        range_m : (n,) float64, m, distance camera centre -> surface point.
        cos_incidence : (n,) float64, cosine of the angle between the surface normal and the
            direction to the camera (> 0 for front-facing points).
        """
        c = np.maximum(np.asarray(cos_incidence, dtype=np.float64), 1e-12)
        return np.asarray(range_m, dtype=np.float64) * self.pixel_pitch_m / self.focal_length_m / c


@cache
def _bounding_tan_half_fov(camera: Camera) -> tuple[float, float]:
    """Largest |x/z|, |y/z| over 64 samples per side of the undistorted sensor border
    (cached per camera: frozen, hashable)."""
    n = 64
    w, h = float(camera.width_px), float(camera.height_px)
    s = np.linspace(0.0, 1.0, n)
    border = np.concatenate(
        [
            np.column_stack([s * w, np.zeros(n)]),
            np.column_stack([s * w, np.full(n, h)]),
            np.column_stack([np.zeros(n), s * h]),
            np.column_stack([np.full(n, w), s * h]),
        ]
    )
    rays = camera.pixel_rays(border)
    return float(np.abs(rays[:, 0]).max()), float(np.abs(rays[:, 1]).max())
