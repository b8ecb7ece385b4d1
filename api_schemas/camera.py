"""The thermal camera: pinhole intrinsics, lens distortion, depth band, resolution requirement.

``CameraModel`` is the camera's one definition: the API's camera and the fields of
``planning.camera.Camera`` (which adds the projection, frustum and footprint behaviour to it).
Each default and its reason stand here once.
"""

from __future__ import annotations

from pydantic import Field, FiniteFloat, model_validator

from api_schemas.common import Frozen
from api_schemas.rules import relation_error

__all__ = ["CameraModel"]

# OpenCV order (k1, k2, p1, p2, k3), dimensionless, on normalised image coordinates.
Distortion = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]


class CameraModel(Frozen):
    """Thermal camera (optical frame: z forward, x right, y down). Defaults: the paper's
    uncooled microbolometer, 640 x 512 px, 17 um pitch, 12 mm lens, an ideal pinhole."""

    width_px: int = Field(default=640, ge=1, description="Sensor width in pixels (paper's).")
    height_px: int = Field(default=512, ge=1, description="Sensor height in pixels (paper's).")
    pixel_pitch_m: FiniteFloat = Field(
        default=17e-6, gt=0, description="Pixel pitch in metres (usual for 640x512 bolometers)."
    )
    focal_length_m: FiniteFloat = Field(
        default=12e-3, gt=0, description="Lens focal length in metres (paper's lens)."
    )
    # Below ~0.3 m the lamp and tool crowd the part and the 12 mm lens is out of focus.
    min_standoff_m: FiniteFloat = Field(
        default=0.30, gt=0, description="Nearest usable depth (m), <= ideal_standoff_m."
    )
    # Beyond ~0.8 m the pixel footprint exceeds ~1.1 mm and the lamp irradiance has fallen to
    # a third of its value at the ideal standoff.
    max_standoff_m: FiniteFloat = Field(
        default=0.80, gt=0, description="Farthest usable depth (m), >= ideal_standoff_m."
    )
    # The 0.44 x 0.36 m field of view at 0.5 m spans a whole frame tube section, with a
    # 0.71 mm pixel footprint.
    ideal_standoff_m: FiniteFloat = Field(
        default=0.50,
        gt=0,
        description="Standoff of the candidate views (m), in [min_standoff_m, max_standoff_m].",
    )
    # 1.5 mm keeps a ~3 x 3 px averaging kernel below the 5 mm mesh element and typical
    # defect sizes.
    max_pixel_footprint_m: FiniteFloat = Field(
        default=1.5e-3, gt=0, description="Largest slant footprint of a pixel on the surface (m)."
    )
    # Lens fields: what a calibration (``planning.calibration``) measures. The defaults are an
    # ideal pinhole, with which every projection runs the plain pinhole formulas.
    distortion: Distortion = Field(
        default=(0.0, 0.0, 0.0, 0.0, 0.0),
        description="OpenCV lens distortion (k1, k2, p1, p2, k3) on normalised coordinates; "
        "zeros = no distortion.",
    )
    principal_point_px: tuple[FiniteFloat, FiniteFloat] | None = Field(
        default=None,
        description="Principal point (u, v) in pixels; null = the sensor centre (w/2, h/2).",
    )
    aspect_ratio: FiniteFloat = Field(
        default=1.0, gt=0, description="fy / fx (1 for square pixels; a calibration measures it)."
    )

    @model_validator(mode="after")
    def _standoffs_ordered(self) -> CameraModel:
        if not self.min_standoff_m <= self.ideal_standoff_m <= self.max_standoff_m:
            raise relation_error(
                "unordered",
                "standoffs must satisfy min_standoff_m <= ideal_standoff_m <= max_standoff_m, "
                f"got {self.min_standoff_m}, {self.ideal_standoff_m}, {self.max_standoff_m}",
            )
        return self
