"""Pinhole model of the thermal camera: intrinsics, distortion, frustum, depth band, footprint.

Distortion is OpenCV's Brown-Conrady model ``(k1, k2, p1, p2, k3)`` on normalised image
coordinates. With the defaults (zero distortion, principal point at the sensor centre, square
pixels) every method runs the plain pinhole formulas, bit for bit as before distortion existed.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planning.camera.distortion import distort, undistort
from planning.errors import CoverageError

__all__ = ["Camera"]


@dataclass(frozen=True)
class Camera:
    """An uncooled microbolometer camera with a fixed lens (optical frame: z forward, x right, y down).

    Defaults are the paper's camera: 640 x 512 px, 17 um pitch, 12 mm lens.
    """

    width_px: int = 640  # paper's sensor
    height_px: int = 512  # paper's sensor
    pixel_pitch_m: float = 17e-6  # usual pitch of 640x512 microbolometers
    focal_length_m: float = 12e-3  # paper's lens
    # Depth band: below ~0.3 m the lamp and tool crowd the part and the 12 mm lens is out of
    # focus; beyond ~0.8 m the pixel footprint exceeds ~1.1 mm and the lamp irradiance has fallen
    # to a third of its value at the ideal standoff.
    min_standoff_m: float = 0.30
    max_standoff_m: float = 0.80
    # Ideal standoff: the 0.44 x 0.36 m field of view at 0.5 m spans a whole frame tube section,
    # with a 0.71 mm pixel footprint.
    ideal_standoff_m: float = 0.50
    # Largest admissible footprint of one pixel on the surface (slant-corrected): 1.5 mm keeps
    # a ~3 x 3 px averaging kernel below the 5 mm mesh element and typical defect sizes.
    max_pixel_footprint_m: float = 1.5e-3
    # Calibrated lens (``planning.calibration``); the defaults are an ideal pinhole.
    # OpenCV order (k1, k2, p1, p2, k3), dimensionless, on normalised coordinates.
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    # Principal point (u, v) in pixels; None = the sensor centre (w/2, h/2).
    principal_point_px: tuple[float, float] | None = None
    # fy / fx: 1 for square pixels; a calibration reports it separately.
    aspect_ratio: float = 1.0

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            if int(getattr(self, name)) <= 0:
                raise CoverageError(f"Camera.{name} must be a positive pixel count")
        for name in ("pixel_pitch_m", "focal_length_m", "max_pixel_footprint_m"):
            if not float(getattr(self, name)) > 0.0:
                raise CoverageError(f"Camera.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 < self.min_standoff_m <= self.ideal_standoff_m <= self.max_standoff_m:
            raise CoverageError(
                "Camera standoffs must satisfy 0 < min_standoff_m <= ideal_standoff_m <= "
                f"max_standoff_m, got {self.min_standoff_m}, {self.ideal_standoff_m}, "
                f"{self.max_standoff_m}"
            )
        d = tuple(float(c) for c in self.distortion)
        if len(d) != 5 or not all(np.isfinite(d)):
            raise CoverageError(
                f"Camera.distortion must be 5 finite numbers (k1, k2, p1, p2, k3), got {d!r}"
            )
        object.__setattr__(self, "distortion", d)
        if not (np.isfinite(self.aspect_ratio) and self.aspect_ratio > 0.0):
            raise CoverageError(f"Camera.aspect_ratio must be > 0, got {self.aspect_ratio!r}")
        if self.principal_point_px is not None:
            pp = tuple(float(c) for c in self.principal_point_px)
            if len(pp) != 2 or not all(np.isfinite(pp)):
                raise CoverageError(
                    f"Camera.principal_point_px must be (u, v) in pixels, got {pp!r}"
                )
            object.__setattr__(self, "principal_point_px", pp)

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
        return self._bounding_tan_half_fov

    @cached_property
    def _bounding_tan_half_fov(self) -> tuple[float, float]:
        n = 64
        w, h = float(self.width_px), float(self.height_px)
        s = np.linspace(0.0, 1.0, n)
        border = np.concatenate(
            [
                np.column_stack([s * w, np.zeros(n)]),
                np.column_stack([s * w, np.full(n, h)]),
                np.column_stack([np.zeros(n), s * h]),
                np.column_stack([np.full(n, w), s * h]),
            ]
        )
        rays = self.pixel_rays(border)
        return float(np.abs(rays[:, 0]).max()), float(np.abs(rays[:, 1]).max())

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
