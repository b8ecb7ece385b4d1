"""Walls a pixel's curve cannot tell from one the record does not reach: unresolved.

:func:`thermal.analysis_maps.beyond_window` refuses a wall whose diffusion time exceeds four
records; below that limit a noisy pixel of a thicker wall can still land, and with a 1-sigma
of a few % (the curvature of its own fit, blind to the one-sided likelihood near the limit).
Measured: a 5 mm plate under a step of 50 s (reach 4.7 mm) at 20 mK, analysed against its
own sound curve, read "ok" at 2.7-3.9 mm on 16 % of its pixels.

Test: a score test of the fitted wall against the reach ``sqrt(4 alpha t_end)``. With the
amplitude ``A`` the fit used (thermal.thickness.time_fit: the early frames', where every wall
is still semi-infinite; a free amplitude would let a scaled reference pass for a hole whose
contrast saturates sideways), the residual ``r = T - A g_reach`` is projected on the
direction ``d = g_fit - g_reach``. If the pixel is as thick as the reach or thicker, ``r`` is
the frame noise (variance ``s^2`` per frame) plus the early frames' amplitude error along
``g_reach`` (variance ``e s^2 / (sum_early g_reach)^2``), so
``z = r.d / sqrt(s^2 |d|^2 + var_A (g_reach.d)^2)`` is a unit normal; a wall is kept only when
``z > Z_REACH`` (3: a pixel beyond the reach passes with probability 0.13 %). Without the
amplitude term, a 0.5 % amplitude error of 5 early frames at 20 mK reads as a 3 mm wall.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from thermal.analysis_maps import MAX_WINDOWS
from thermal.thickness import UNRESOLVED, Forward, Reason, ThicknessMap

__all__ = ["Z_REACH", "within_reach"]

Z_REACH = 3.0
_PIXELS_PER_BLOCK = 4096


def within_reach(
    tm: ThicknessMap,
    frames: np.ndarray,
    times_s: np.ndarray,
    forward: Forward,
    grid_m: np.ndarray,
    noise_k: np.ndarray,
    alpha: float,
    amplitude_smoothing_px: float = 0.0,
) -> ThicknessMap:
    """``tm`` with the walls its pixels' curves cannot tell from the reach unresolved.

    ``frames`` (n, h, w) K and ``times_s`` (n,) s are the window the walls were fitted on,
    ``grid_m`` (m,) uniform the fit's table, ``noise_k`` (h, w) the pixels' temporal noise;
    ``tm.params["early_frames"]`` the frames (after the first) that set the amplitude, and
    ``amplitude_smoothing_px`` the Gaussian the fit smoothed it by (its noise variance then
    shrinks by the kernel's sum of squared weights, ~1 / (4 pi s^2)).
    """
    t = np.asarray(times_s, dtype=np.float64)
    n = t.size
    reach = float(np.sqrt(MAX_WINDOWS * alpha * float(t[-1])))
    grid = np.asarray(grid_m, dtype=np.float64)
    table = np.stack([np.asarray(forward(float(z), t), np.float64) for z in grid])
    far = np.asarray(forward(reach, t), np.float64)
    n_early = int(tm.params["early_frames"])
    early = slice(1, n_early + 1)
    amp_map = np.asarray(frames[early], dtype=np.float64).sum(axis=0)
    s = amplitude_smoothing_px
    if s > 0:
        amp_map = ndimage.gaussian_filter(amp_map, s, mode="nearest")
    shrink = 1.0 / (4.0 * np.pi * s * s) if s > 0.5 else 1.0
    far_early = float(far[early].sum())
    if not far_early > 0:
        return tm
    z = tm.thickness_m.ravel()
    flat = frames.reshape(n, -1)
    var = np.maximum(noise_k.ravel().astype(np.float64) ** 2, 1e-30)
    beyond = np.zeros(z.size, dtype=bool)
    cand = np.flatnonzero(np.isfinite(z) & (z < reach))
    for i0 in range(0, cand.size, _PIXELS_PER_BLOCK):
        idx = cand[i0 : i0 + _PIXELS_PER_BLOCK]
        pos = np.clip((z[idx] - grid[0]) / (grid[1] - grid[0]), 0.0, grid.size - 1.0)
        j = np.minimum(pos.astype(int), grid.size - 2)
        w = (pos - j)[:, None]
        curves = (1.0 - w) * table[j] + w * table[j + 1]
        data = np.asarray(flat[:, idx], dtype=np.float64).T
        amp = amp_map.ravel()[idx] / far_early
        d = curves - far[None]
        rd = np.einsum("pn,pn->p", data - amp[:, None] * far[None], d)
        var_amp = shrink * var[idx] * n_early / far_early**2
        spread = var[idx] * np.einsum("pn,pn->p", d, d) + var_amp * (d @ far) ** 2
        beyond[idx] = rd <= Z_REACH * np.sqrt(np.maximum(spread, 1e-300))
    if not beyond.any():
        return tm
    mask = beyond.reshape(tm.thickness_m.shape)
    flags, reasons = tm.flags.copy(), tm.reasons.copy()
    flags[mask] = UNRESOLVED
    reasons[mask] = Reason.NO_CONTRAST
    return tm.with_flags(flags, reasons)
