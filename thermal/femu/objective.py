"""The thickness pipeline on a simulated thermogram with camera noise (the FEMU z_model).

:func:`pipeline_thickness` is the ONE place where FEMU calls the project's thickness pipeline
(``thermal.analysis.analyse``); adapting FEMU to a new ``analyse`` signature is one line here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel
from thermal.analysis import analyse
from thermal.errors import ThermalError
from thermal.thermogram import Thermogram

__all__ = ["CameraNoise", "add_camera_noise", "pipeline_thickness"]


@dataclass(frozen=True)
class CameraNoise:
    """White temporal noise of an uncooled microbolometer on a small patch of pixels.

    The same realisation (``seed``) is drawn at every evaluation (common random numbers), so the
    objective is a deterministic function of the design and optimisers can compare designs.
    """

    netd_k: float = 0.05  # the paper's camera: NETD ~50 mK
    pixels: int = 16  # a 4 x 4 patch; its median thickness is what a map region reports
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.netd_k) and self.netd_k >= 0):
            raise ThermalError(f"noise.netd_k must be a finite number >= 0 K; got {self.netd_k!r}")
        if self.pixels < 1:
            raise ThermalError(f"noise.pixels must be >= 1; got {self.pixels!r}")


def add_camera_noise(thermogram: Thermogram, noise: CameraNoise) -> Thermogram:
    """The measurement-point curve copied onto ``noise.pixels`` pixels, plus Gaussian noise.

    Parameters
    ----------
    thermogram : Thermogram
        A simulation, frames (n, p, 1) in K; the curve is ``frames[:, centre_index, 0]``.

    Returns
    -------
    Thermogram
        Frames (n, 1, pixels), float64, K.
    """
    index = int(thermogram.metadata.get("centre_index", 0))
    curve = np.asarray(thermogram.frames[:, index, 0], dtype=np.float64)
    rng = np.random.default_rng(noise.seed)
    frames = curve[:, None, None] + rng.normal(0.0, noise.netd_k, (curve.size, 1, noise.pixels))
    return dataclasses.replace(thermogram, frames=frames)


def pipeline_thickness(thermogram: Thermogram, options: AnalysisOptionsModel) -> float:
    """Median thickness (m) the project's pipeline finds on ``thermogram``; NaN if unresolved.

    NaN when fewer than half of the pixels get a finite thickness (the pipeline could not
    resolve the wall with this record).
    """
    result = analyse(thermogram, options)
    z = np.asarray(result.thickness.thickness_m, dtype=np.float64)
    finite = z[np.isfinite(z)]
    if 2 * finite.size < z.size:
        return math.nan
    return float(np.median(finite))
