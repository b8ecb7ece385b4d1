"""The sound area of :func:`thermal.analysis.analyse`: found automatically, its median
curve, and the slab fitted on it (``--fit-material``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import ndimage

from api_schemas.analysis import AnalysisOptionsModel
from thermal.analysis_options import Material
from thermal.defects import DefectMap
from thermal.errors import AnalysisError
from thermal.heating import Heating
from thermal.material_fit import SlabParameters, fit_slab
from thermal.preprocess import CoolingSequence

__all__ = ["fit_material", "sound_area", "sound_curve"]


def sound_area(seq: CoolingSequence, signal: np.ndarray, defects: DefectMap) -> np.ndarray:
    """The sound area (h, w) bool found automatically (when no --reference is given).

    Rule: the pixels with signal, outside every defect region grown by 3 px, whose late rise
    (mean of the last tenth of the window) lies within 1.5 robust sigma (1.4826 MAD) of the
    median late rise of those pixels. The late rise separates what the detector may miss
    (a deep hole, a thinner wall, an unheated edge: each heats or cools the wall behind it
    to a different plateau) from the typical wall; the median curve over the area is then the
    sound curve, whatever strip a user would have picked.
    """
    grown = ndimage.binary_dilation(defects.defects, iterations=3)
    candidate = signal & ~grown
    n = seq.frames.shape[0]
    late = np.asarray(seq.frames[n - max(1, n // 10) :], dtype=np.float64).mean(axis=0)
    values = late[candidate]
    if values.size < 10:
        raise AnalysisError(
            "no sound area found (fewer than 10 pixels with signal outside the defects); "
            "give --reference x0,y0,x1,y1"
        )
    med = float(np.median(values))
    sigma = 1.4826 * float(np.median(np.abs(values - med))) + 1e-12
    return np.asarray(candidate & (np.abs(late - med) <= 1.5 * sigma))


def sound_curve(seq: CoolingSequence, sound: np.ndarray) -> np.ndarray:
    """Median rise (n,) over the sound pixels (h, w) bool."""
    n = seq.frames.shape[0]
    return np.asarray(np.median(seq.frames.reshape(n, -1)[:, sound.ravel()], axis=1), np.float64)


def fit_material(
    seq: CoolingSequence,
    heating: Heating,
    material: Material,
    sound: np.ndarray,
    opts: AnalysisOptionsModel,
) -> Material:
    """Slab parameters fitted on the sound area's median curve (thermal.material_fit)."""
    if material.model != "slab":
        raise AnalysisError("--fit-material fits the slab model: give --diffusivity-m2s")
    free: tuple[str, ...] = ("diffusion_time_s", "biot")
    if heating.kind != "flash":
        free = (*free, "lag_s")
    tau0 = (
        opts.nominal_thickness_m**2 / material.diffusivity_m2s
        if opts.nominal_thickness_m is not None
        else 0.5 * float(seq.times_s[-1])
    )
    fit = fit_slab(
        seq.times_s,
        sound_curve(seq, sound),
        replace(heating, start_s=0.0),
        SlabParameters(tau0, 1e-3, max(material.lag_s, 1e-3)),
        free=free,
    )
    tau = fit.parameters.diffusion_time_s
    alpha = material.diffusivity_m2s
    if opts.nominal_thickness_m is not None:
        alpha = opts.nominal_thickness_m**2 / tau
    return Material(
        "slab",
        alpha,
        biot=fit.parameters.biot,
        lag_s=fit.parameters.lag_s if "lag_s" in free else material.lag_s,
        fitted=True,
        sound_thickness_m=float(np.sqrt(alpha * tau)),
        fit_misfit=fit.misfit,
    )
