"""Thickness by fitting each pixel's curve in the time domain, amplitude set at early times.

Used with :func:`thermal.slab.reference_forward`, whose curves all start as the sound
reference does: at early times every wall is semi-infinite, so the ratio of a pixel's rise to
the reference's over the first frames is its illumination / absorptance factor ``A``. With
``A`` fixed there, the curve's later excess over the reference is the whole thickness signal
(a step-heated wall's contrast is mostly amplitude, which a phase fit throws away). The
thickness minimises ``mean((T / A - g_L)^2)`` over a grid, refined by a parabola through the
best entry and its neighbours.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from thermal.errors import AnalysisError
from thermal.thickness.flags import Reason, ThicknessLimits, ThicknessMap, limit_flags
from thermal.thickness.forward import Forward

__all__ = ["time_domain_thickness"]

_PIXELS_PER_BLOCK = 4096


def _refine(cost: np.ndarray, j: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Vertex of the parabola through the costs at j-1, j, j+1 (grid assumed uniform)."""
    jj = np.clip(j, 1, grid.size - 2)
    rows = np.arange(cost.shape[0])
    c0, c1, c2 = cost[rows, jj - 1], cost[rows, jj], cost[rows, jj + 1]
    den = c0 - 2.0 * c1 + c2
    shift = np.where(den > 0, 0.5 * (c0 - c2) / np.where(den > 0, den, 1.0), 0.0)
    step = grid[1] - grid[0]
    return np.asarray(grid[jj] + np.clip(shift, -1.0, 1.0) * step)


def _amplitudes(
    frames: np.ndarray, curves: np.ndarray, early_frames: int, smoothing_px: float
) -> np.ndarray:
    """Per-pixel amplitude ``A`` (h*w,): the early-frame sum over the model's (median wall)."""
    early = slice(1, early_frames + 1)
    ref_early = float(np.median(curves[:, early].sum(axis=1)))
    if not ref_early > 0:
        raise AnalysisError("the model does not rise over the early frames: no amplitude")
    early_sum = np.asarray(frames[early], dtype=np.float64).sum(axis=0)
    amp_map = (
        ndimage.gaussian_filter(early_sum, smoothing_px, mode="nearest")
        if smoothing_px > 0
        else early_sum
    )
    return np.asarray(amp_map.ravel() / ref_early)


def _fit(
    flat: np.ndarray, amp_all: np.ndarray, curves: np.ndarray, grid: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Best wall (p,) m and relative residual (p,) of pixels ``flat`` (n, p) scaled by 1/A."""
    n, p = flat.shape
    g2 = (curves * curves).mean(axis=1)
    z = np.empty(p)
    rel = np.empty(p)
    for i0 in range(0, p, _PIXELS_PER_BLOCK):
        sl = slice(i0, min(i0 + _PIXELS_PER_BLOCK, p))
        data = np.asarray(flat[:, sl], dtype=np.float64).T
        amp = amp_all[sl]
        norm = data / np.where(amp > 0, amp, 1.0)[:, None]
        cost = (norm * norm).mean(axis=1)[:, None] - 2.0 * (norm @ curves.T) / n + g2[None]
        j = np.argmin(cost, axis=1)
        z[sl] = _refine(cost, j, grid)
        rel[sl] = np.sqrt(np.maximum(cost[np.arange(j.size), j], 0.0) / np.maximum(g2[j], 1e-300))
    return z, rel


def time_domain_thickness(
    frames: np.ndarray,
    times_s: np.ndarray,
    forward: Forward,
    grid_m: np.ndarray,
    *,
    early_frames: int | None = None,
    amplitude_smoothing_px: float = 0.0,
    limits: ThicknessLimits | None = None,
) -> ThicknessMap:
    """Per-pixel thickness from the time curves (see the module docstring).

    Parameters
    ----------
    frames : ndarray, shape (n, h, w)
        Analysis window, K above the cold frames.
    times_s : ndarray, shape (n,)
        Times since the heating start, s.
    grid_m : ndarray, shape (m,), uniform
        Candidate thicknesses, m.
    early_frames : int, optional
        Frames (after the first) over which ``A`` is set; default: the first 2 % of the window
        (at least 3), short against the diffusion time of the walls a record resolves (the
        1 mm hole of the Plexiglas sample departs from the reference after ~0.1 tau = 0.9 s;
        its 50 s record gives 5 frames = 1 s).
    amplitude_smoothing_px : float
        Gaussian smoothing of the early-frame sum before it sets ``A`` (0: none).
    """
    n, h, w = frames.shape
    grid = np.asarray(grid_m, dtype=np.float64)
    if early_frames is None:
        early_frames = max(3, round(0.02 * n))
    if grid.size < 3 or n < early_frames + 2:
        raise AnalysisError("time-domain fit needs >= 3 thicknesses and > early_frames frames")
    curves = np.stack([np.asarray(forward(float(z), times_s), np.float64) for z in grid])
    amp_all = _amplitudes(frames, curves, early_frames, amplitude_smoothing_px)
    z, rel = _fit(frames.reshape(n, -1), amp_all, curves, grid)
    reasons = np.zeros(h * w, dtype=np.uint8)
    reasons[z <= grid[0]] = Reason.TABLE_LOW
    reasons[z >= grid[-1]] = Reason.TABLE_HIGH
    flags, reasons = limit_flags(z, limits or ThicknessLimits(), reasons)
    bad = reasons >= Reason.NO_CONTRAST
    confidence = np.where(bad, 0.0, 1.0 / (1.0 + (rel / 0.03) ** 2))
    return ThicknessMap(
        thickness_m=np.where(bad, np.nan, z).reshape(h, w),
        confidence=confidence.reshape(h, w),
        flags=flags.reshape(h, w),
        reasons=reasons.reshape(h, w),
        method="model",
        params={"fit": "time_domain", "early_frames": early_frames, "grid_size": int(grid.size)},
    )
