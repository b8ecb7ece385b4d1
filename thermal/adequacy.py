"""Model-adequacy check: does the 1-D model at the estimated thickness describe the pixel?

A phase fit always returns a number; whether the model it came from describes the record is a
separate question, answered here in the time domain. For each pixel with a thickness, the
model curve ``g(t; z)`` (interpolated between the curves of a thickness grid) is scaled by the
least-squares amplitude ``A`` (the absorbed energy, unknown per pixel), and

    misfit = rms(T / (A g) - 1)

(``A`` the mean of ``T / g``, the residual taken relative to ``A g`` sample by sample) is the
share of the signal the model leaves unexplained; it includes the energy balance (a
record whose late rise falls below the adiabatic plateau, e.g. by losses, misses it for every
``A``). The noise floor is the pixel's own temporal noise (second differences, robust), so a
noisy pixel is not failed for its noise. A pixel fails when its misfit exceeds ``max_misfit``
and its residual exceeds ``noise_factor`` times its noise.

Signal: :func:`signal_to_noise` is the largest 5-frame mean of the rise over the pixel's
noise. Below ``MIN_SNR`` (5) the pixel has no signal (background, an unheated or unseen
spot): it gets no thickness and no defect call, whatever its fit says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thermal.errors import AnalysisError
from thermal.thickness.forward import Forward

__all__ = ["MIN_SNR", "Adequacy", "model_adequacy", "signal_to_noise", "temporal_noise"]

_PIXELS_PER_BLOCK = 8192
# A 5-frame mean of pure noise peaks near 1.6 sigma over a few hundred frames (sigma / sqrt 5
# times ~3.5); 5 sigma is signal, with margin for non-Gaussian noise.
MIN_SNR = 5.0
_SIGNAL_FRAMES = 5


def temporal_noise(frames: np.ndarray) -> np.ndarray:
    """Robust temporal noise (h, w) K of ``frames`` (n, h, w): 1.4826 MAD of the second
    differences / sqrt(6) (a smooth rise leaves the second differences alone)."""
    d2 = np.diff(np.asarray(frames, dtype=np.float64), 2, axis=0)
    return np.asarray(1.4826 * np.median(np.abs(d2), axis=0) / np.sqrt(6.0))


def signal_to_noise(frames: np.ndarray) -> np.ndarray:
    """Largest 5-frame mean of the rise over the temporal noise, (h, w) float64.

    ``frames`` (n, h, w) K is the rise above the cold frames (n >= 5).
    """
    data = np.asarray(frames, dtype=np.float64)
    if data.shape[0] < _SIGNAL_FRAMES:
        raise AnalysisError(f"the signal check needs >= {_SIGNAL_FRAMES} frames")
    kernel = np.ones(_SIGNAL_FRAMES) / _SIGNAL_FRAMES
    c = np.cumsum(np.concatenate([np.zeros((1, *data.shape[1:])), data]), axis=0)
    means = (c[_SIGNAL_FRAMES:] - c[:-_SIGNAL_FRAMES]) * kernel[0]
    return np.asarray(means.max(axis=0) / (temporal_noise(data) + 1e-12))


@dataclass(frozen=True)
class Adequacy:
    """Per-pixel result of :func:`model_adequacy`.

    Attributes
    ----------
    misfit : ndarray, shape (h, w), float64 — rms relative residual; NaN without thickness
    noise_k : ndarray, shape (h, w), float64 — temporal noise, K (robust)
    amplitude : ndarray, shape (h, w), float64 — least-squares scale of the model curve
    fails : ndarray, shape (h, w), bool
    """

    misfit: np.ndarray
    noise_k: np.ndarray
    amplitude: np.ndarray
    fails: np.ndarray


def _curves(forward: Forward, grid_m: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    return np.stack([np.asarray(forward(float(z), times_s), dtype=np.float64) for z in grid_m])


def _block_misfit(
    data: np.ndarray, z: np.ndarray, noise: np.ndarray, grid: np.ndarray, curves: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Misfit, amplitude and relative noise (p,) of pixels ``data`` (p, n) at walls ``z`` (p,),
    their curves interpolated from ``curves`` (m, n) on ``grid`` (m,)."""
    zc = np.clip(z, grid[0], grid[-1])
    j = np.clip(np.searchsorted(grid, zc) - 1, 0, grid.size - 2)
    t = ((zc - grid[j]) / (grid[j + 1] - grid[j]))[:, None]
    g = (1.0 - t) * curves[j] + t * curves[j + 1]
    # Relative to the model, sample by sample: the ratio T / g is the pixel's unknown
    # energy wherever the model holds, so its spread is the misfit (uniform in time, so
    # the late frames, where losses and lateral flow show, count as much as the peak).
    late = g > 1e-9 * g.max(axis=1, keepdims=True)
    safe = np.where(late, g, 1.0)
    ratio = np.where(late, data / safe, np.nan)
    a = np.nanmean(ratio, axis=1)
    rel = ratio / a[:, None] - 1.0
    rel_noise = noise[:, None] / np.abs(a[:, None] * safe)
    misfit = np.sqrt(np.nanmean(rel * rel, axis=1))
    noise_rms = np.sqrt(np.nanmean(np.where(late, rel_noise, np.nan) ** 2, axis=1))
    return misfit, a, noise_rms


def model_adequacy(
    frames: np.ndarray,
    times_s: np.ndarray,
    thickness_m: np.ndarray,
    forward: Forward,
    grid_m: np.ndarray,
    *,
    max_misfit: float = 0.02,
    noise_factor: float = 3.0,
) -> Adequacy:
    """Check every pixel with a finite thickness (see the module docstring).

    Parameters
    ----------
    frames : ndarray, shape (n, h, w)
        The analysis window (rise above the cold frames), K.
    times_s : ndarray, shape (n,)
        Times since the heating start, s.
    thickness_m : ndarray, shape (h, w)
        Estimated thickness, m (NaN: not checked).
    forward : Forward
        The model the thickness came from.
    grid_m : ndarray, shape (m,), increasing
        Thicknesses whose curves are interpolated (the model table's grid).
    """
    n, h, w = frames.shape
    grid = np.asarray(grid_m, dtype=np.float64)
    if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0):
        raise AnalysisError("adequacy grid must be >= 2 increasing thicknesses")
    curves = _curves(forward, grid, times_s)
    z = thickness_m.reshape(-1)
    flat = frames.reshape(n, -1)
    misfit = np.full(z.size, np.nan)
    noise = np.zeros(z.size)
    amp = np.full(z.size, np.nan)
    above_noise = np.zeros(z.size, dtype=bool)
    for i0 in range(0, z.size, _PIXELS_PER_BLOCK):
        sl = slice(i0, min(i0 + _PIXELS_PER_BLOCK, z.size))
        block = np.asarray(flat[:, sl], dtype=np.float64).T  # (p, n)
        d2 = np.diff(block, 2, axis=1)
        noise[sl] = 1.4826 * np.median(np.abs(d2), axis=1) / np.sqrt(6.0)
        zb = z[sl]
        ok = np.isfinite(zb)
        if not ok.any():
            continue
        idx = np.flatnonzero(ok) + i0
        misfit[idx], amp[idx], rel_noise = _block_misfit(
            block[ok], zb[ok], noise[sl][ok], grid, curves
        )
        above_noise[idx] = misfit[idx] > noise_factor * rel_noise
    fails = above_noise & (misfit > max_misfit)
    return Adequacy(
        misfit=misfit.reshape(h, w),
        noise_k=noise.reshape(h, w),
        amplitude=amp.reshape(h, w),
        fails=fails.reshape(h, w),
    )
