"""Defect detection from phase contrast against the sound area: ``defects.npy``, a score, depths.

Rule (documented threshold, no tuning per file):

1. The phase image at one bin (default: bin 1 of the plain FFT of the cooling, the peer's
   image, whose contrast integrates the deepest information) is smoothed by a Gaussian of
   ``smoothing_px`` (3 px: the FE mesh / detector pattern of a few px averages out, a defect
   of a few mm across does not).
2. The sound phase is the median over ``reference`` when given; otherwise it is estimated
   automatically as a robust quadratic surface over the image (iteratively refitted without
   the pixels beyond 2.5 sigma), which also takes out the slow lateral trends of a finite
   ROI (edges, non-uniform heating).
3. ``score`` = (sound - phase) / sigma, with sigma the robust spread (1.4826 MAD) of the
   sound pixels: a subsurface defect delays the response, so its phase is lower.
4. ``defects = score > threshold`` (3: a Gaussian sound area crosses it at 0.13 % of its
   pixels), each connected region cut at half its peak score (half-maximum sizing), then
   components smaller than ``min_pixels`` are dropped.

Depth: for each connected defect region, the blind frequency of its median phase contrast
against the sound phase, ``depth = C1 sqrt(alpha / (pi f_b))``, where the band resolves one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from thermal.errors import AnalysisError
from thermal.ppt import PPTResult
from thermal.thickness.blind import blind_frequency
from thermal.thickness.forward import reference_phase, wrap_phase

__all__ = ["DefectMap", "DefectOptions", "DefectRegion", "detect_defects", "sound_surface"]


@dataclass(frozen=True)
class DefectOptions:
    """Parameters of the rule in the module docstring."""

    bin_index: int = 1
    smoothing_px: float = 3.0
    threshold: float = 3.0
    min_pixels: int = 5
    # Quadratic: a plane misses the bowl of a finite ROI's edges; higher orders start to
    # follow defects as large as a fifth of the image.
    surface_order: int = 2


@dataclass(frozen=True)
class DefectRegion:
    """One connected defect: its size, centroid (x, y) in px and depth (m) where resolved."""

    pixels: int
    centroid_px: tuple[float, float]
    depth_m: float | None


@dataclass(frozen=True)
class DefectMap:
    """Output of :func:`detect_defects`.

    Attributes
    ----------
    defects : ndarray, shape (h, w), bool
    score : ndarray, shape (h, w), float32 — robust z of the phase delay against the sound area
    regions : tuple of DefectRegion
    labels : ndarray, shape (h, w), int32 — 0 sound, i + 1 in ``regions[i]``
    bin_freq_hz : float — frequency of the phase image used
    """

    defects: np.ndarray
    score: np.ndarray
    regions: tuple[DefectRegion, ...]
    labels: np.ndarray
    bin_freq_hz: float


def sound_surface(image: np.ndarray, order: int = 2, iterations: int = 4) -> np.ndarray:
    """Robust polynomial surface (h, w) of ``image`` (h, w): refitted without outliers."""
    h, w = image.shape
    y, x = np.mgrid[:h, :w]
    xs, ys = x.ravel() / max(w - 1, 1) - 0.5, y.ravel() / max(h - 1, 1) - 0.5
    cols = [xs**i * ys**j for i in range(order + 1) for j in range(order + 1 - i)]
    design = np.stack(cols, axis=1)
    b = image.ravel().astype(np.float64)
    # Start from the median, not a plain least-squares fit: a strong defect would bend the
    # first surface enough to hide itself in the spread.
    dev = np.abs(b - np.median(b))
    keep = dev < 2.5 * 1.4826 * np.median(dev) + 1e-15
    coef = np.zeros(design.shape[1])
    for _ in range(iterations):
        coef = np.linalg.lstsq(design[keep], b[keep], rcond=None)[0]
        r = b - design @ coef
        sigma = 1.4826 * np.median(np.abs(r[keep])) + 1e-15
        keep = np.abs(r) < 2.5 * sigma
    return np.asarray((design @ coef).reshape(h, w))


def detect_defects(
    result: PPTResult,
    *,
    reference: tuple[int, int, int, int] | None = None,
    options: DefectOptions | None = None,
    diffusivity_m2s: float | None = None,
    c1: float = 1.82,
) -> DefectMap:
    """Defect map of a PPT result by the rule of the module docstring.

    Parameters
    ----------
    result : PPTResult
        Phase (n_freq, h, w) rad of the analysis window.
    reference : (x0, y0, x1, y1), optional
        Sound area in pixels (exclusive ends); default: estimated (robust surface).
    diffusivity_m2s, c1 : optional
        For the depth of each region (None: no depth).
    """
    opts = options or DefectOptions()
    if not 1 <= opts.bin_index < result.freqs_hz.size:
        raise AnalysisError(
            f"defect bin {opts.bin_index} is outside the PPT's 1..{result.freqs_hz.size - 1}"
        )
    phase = ndimage.gaussian_filter(
        result.phase[opts.bin_index].astype(np.float64), opts.smoothing_px, mode="nearest"
    )
    if reference is not None:
        x0, y0, x1, y1 = reference
        sound = np.full(phase.shape, float(np.median(phase[y0:y1, x0:x1])))
    else:
        sound = sound_surface(phase, opts.surface_order)
    delay = sound - phase
    spread = delay[y0:y1, x0:x1] if reference is not None else delay
    sigma = 1.4826 * float(np.median(np.abs(spread - np.median(spread)))) + 1e-12
    score = delay / sigma
    labels, n = ndimage.label(score > opts.threshold)
    if n:
        # Each region ends at half its peak contrast (the usual half-maximum sizing): with a
        # strong defect the smoothed halo stays above the threshold far past the edge.
        peaks = np.asarray(ndimage.maximum(score, labels, index=np.arange(1, n + 1)))
        half = np.concatenate([[np.inf], 0.5 * peaks])[labels]
        labels, n = ndimage.label((labels > 0) & (score >= half))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    big = np.flatnonzero(sizes >= opts.min_pixels)
    big = big[big > 0]
    defects = np.isin(labels, big)
    kept = np.zeros(labels.shape, dtype=np.int32)
    for i, lab in enumerate(big):
        kept[labels == lab] = i + 1
    regions = tuple(_region(result, labels == lab, reference, diffusivity_m2s, c1) for lab in big)
    return DefectMap(
        defects=defects,
        score=score.astype(np.float32),
        regions=regions,
        labels=kept,
        bin_freq_hz=float(result.freqs_hz[opts.bin_index]),
    )


def _region(
    result: PPTResult,
    mask: np.ndarray,
    reference: tuple[int, int, int, int] | None,
    diffusivity_m2s: float | None,
    c1: float,
) -> DefectRegion:
    ys, xs = np.nonzero(mask)
    depth = None
    if diffusivity_m2s is not None:
        if reference is not None:
            ref = reference_phase(result, reference)
        else:
            # The sound spectrum: the median phase of the pixels outside every defect halo.
            halo = ndimage.binary_dilation(mask, iterations=3)
            ref = np.median(result.phase[:, ~halo], axis=1)
        contrast = wrap_phase(np.median(result.phase[:, mask], axis=1) - ref)
        fb, _ = blind_frequency(contrast[:, None], result.freqs_hz)
        if np.isfinite(fb[0]) and fb[0] > 0:
            depth = float(c1 * np.sqrt(diffusivity_m2s / (np.pi * fb[0])))
    return DefectRegion(int(mask.sum()), (float(xs.mean()), float(ys.mean())), depth)
