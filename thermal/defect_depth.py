"""Depths of defect regions from their phase contrast's first physical crossing.

The blind frequency f_b of a region's median phase contrast against the sound phase gives
``depth = C1 sqrt(alpha / (pi f_b))``. The Nyquist bin is never searched (its phase is 0 or
pi for any real record of even length); the lobe starts where the contrast exceeds 3x its
noise; the crossing counts only where the contrast reverses past it; a depth whose 1-sigma
exceeds 20 % is not given.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from thermal.ppt import PPTResult
from thermal.thickness.blind import blind_frequency
from thermal.thickness.forward import reference_phase, wrap_phase

if TYPE_CHECKING:
    from thermal.defects import DefectMap

__all__ = ["with_depths"]

Box = tuple[int, int, int, int]


# A region's depth is given only when its 1-sigma is at most this share of it.
_MAX_REL_DEPTH_SIGMA = 0.2
# The contrast lobe starts where it exceeds this many times the region's phase noise.
_LOBE_FLOOR_SIGMA = 3.0


def _non_nyquist(result: PPTResult) -> np.ndarray:
    """Bins (n_freq,) bool without the Nyquist bin, whose phase is 0 or pi for any real
    record of even length (a crossing there is the transform's, not the defect's)."""
    keep = np.ones(result.freqs_hz.size, dtype=bool)
    nyquist = 0.5 / result.dt_s
    keep &= ~np.isclose(result.freqs_hz, nyquist, rtol=1e-9, atol=0.0)
    return keep


# The contrast past a crossing is checked over this share of its frequency.
_PAST_CROSSING = 0.3


def _reverses(
    contrast: np.ndarray, noise: np.ndarray, result: PPTResult, keep: np.ndarray, f: float
) -> bool:
    """Whether the contrast (n_freq,) changes sign at ``f``: past it, over (f, 1.3 f], its mean
    lies beyond 3 sigma of the noise on the other side. A contrast that only fades into the
    noise crosses zero by chance (example-data2 + 30 mK: at 12 Hz, 0.2 mm for 1.33 mm)."""
    freqs = result.freqs_hz
    low = keep & (freqs > 0) & (freqs < f)
    past = keep & (freqs > f) & (freqs <= (1 + _PAST_CROSSING) * f)
    if not low.any() or not past.any():
        return False
    sign = np.sign(contrast[low][np.argmax(np.abs(contrast[low]) > 3 * noise[low])])
    mean = float(np.mean(sign * contrast[past]))
    return mean < -3.0 * float(np.sqrt(np.sum(noise[past] ** 2))) / past.sum()


def _region_depth(
    contrast: np.ndarray,
    noise: np.ndarray,
    result: PPTResult,
    diffusivity_m2s: float,
    c1: float,
) -> tuple[float | None, float | None]:
    """Depth and its 1-sigma from the first crossing of ``contrast`` (n_freq,) rad, whose
    noise per bin is ``noise`` (n_freq,) rad; (None, None) when not resolved."""
    keep = _non_nyquist(result)
    fb, step = blind_frequency(
        contrast[:, None],
        result.freqs_hz,
        valid_bins=keep,
        floor_rad=_LOBE_FLOOR_SIGMA * noise,
    )
    f = float(fb[0])
    if not (np.isfinite(f) and f > 0) or not _reverses(contrast, noise, result, keep, f):
        return None, None
    # Crossing frequency's 1-sigma: the contrast noise over the slope across the crossing.
    k = int(np.clip(np.searchsorted(result.freqs_hz, f), 1, result.freqs_hz.size - 1))
    slope = float(step[0]) / result.df_hz
    sigma_f = float(noise[k]) / slope if slope > 0 else np.inf
    depth = float(c1 * np.sqrt(diffusivity_m2s / (np.pi * f)))
    sigma = 0.5 * depth * sigma_f / f  # z ~ f^-1/2
    if not sigma <= _MAX_REL_DEPTH_SIGMA * depth:
        return None, None
    return depth, sigma


def with_depths(
    found: DefectMap,
    result: PPTResult,
    reference: Box | None,
    diffusivity_m2s: float,
    c1: float,
) -> DefectMap:
    """``found`` with each region's depth from the blind frequency of its phase contrast.

    The Nyquist bin is never searched; the lobe starts where the contrast exceeds 3x the
    region's phase noise (the pixels' phase scatter over sqrt(pixels), in quadrature with the
    sound reference's), and the depth ends at its first crossing. A depth whose 1-sigma
    (the noise over the contrast's slope at the crossing) exceeds 20 % is not given.
    """
    phase = np.asarray(result.phase)
    if not found.regions:
        return found
    # The sound spectrum and its spread are the same for every region: computed once.
    if reference is not None:
        x0, y0, x1, y1 = reference
        sound = np.zeros(found.labels.shape, dtype=bool)
        sound[y0:y1, x0:x1] = True
        ref = reference_phase(result, reference)
    else:
        # The median phase of the pixels outside every defect halo.
        sound = ~ndimage.binary_dilation(found.defects, iterations=3)
        ref = np.median(phase[:, sound], axis=1)
    spread_out = np.std(wrap_phase(phase[:, sound] - ref[:, None]), axis=1)
    noise_out = 1.2533 * spread_out / np.sqrt(max(int(sound.sum()), 1))
    regions = []
    for i, region in enumerate(found.regions):
        mask = found.labels == i + 1
        inside = phase[:, mask]
        median_in = np.median(inside, axis=1)
        contrast = wrap_phase(median_in - ref)
        spread_in = np.std(wrap_phase(inside - median_in[:, None]), axis=1)
        noise = np.hypot(1.2533 * spread_in / np.sqrt(mask.sum()), noise_out)
        depth, sigma = _region_depth(contrast, noise, result, diffusivity_m2s, c1)
        regions.append(replace(region, depth_m=depth, depth_sigma_m=sigma))
    return replace(found, regions=tuple(regions))
