"""Model-based thickness: a table of model phase spectra matched per pixel.

A table of model phase spectra over a dense thickness grid (any forward model, run through
exactly the same window and PPT as the data) is matched per pixel by amplitude-weighted least
squares over the informative bins, refined by projecting onto the segment between
neighbouring table entries.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from thermal.errors import AnalysisError
from thermal.ppt import PPTOptions, PPTResult
from thermal.thickness.flags import Reason, ThicknessLimits, ThicknessMap, limit_flags
from thermal.thickness.forward import Forward, model_phase, ppt_freqs, wrap_phase

__all__ = ["PhaseTable", "build_phase_table", "model_thickness"]


@dataclass(frozen=True)
class PhaseTable:
    """Model phase spectra over a thickness grid.

    thicknesses_m : (m,) increasing; phase_rad : (m, k) bins 1..k of the PPT; freqs_hz : (k,)
    """

    thicknesses_m: np.ndarray
    phase_rad: np.ndarray
    freqs_hz: np.ndarray


def build_phase_table(
    forward: Forward,
    thicknesses_m: np.ndarray,
    times_s: np.ndarray,
    dt_s: float,
    options: PPTOptions | None = None,
    spread_fraction: float = 0.02,
    max_bins: int = 200,
) -> PhaseTable:
    """Tabulate model phase spectra; keep bins 1..k where the table still varies.

    Bins whose phase spread over the grid is below ``spread_fraction`` of the largest spread
    carry no thickness information (every model is semi-infinite there) and only add noise.
    """
    opts = replace(options or PPTOptions(), max_freq_hz=None)
    grid = np.sort(np.asarray(thicknesses_m, dtype=np.float64))
    if grid.size < 3 or grid[0] <= 0:
        raise AnalysisError("thickness grid needs >= 3 positive values")
    spectra = np.stack([model_phase(forward, float(z), times_s, dt_s, opts) for z in grid])
    # Continuous in thickness: a window holding the heating takes phases past -pi, and a 2 pi
    # jump between neighbouring entries would break the segment interpolation.
    spectra = np.unwrap(spectra, axis=0)
    spread = np.ptp(spectra[:, 1:], axis=0)
    informative = np.flatnonzero(spread >= spread_fraction * spread.max())
    k = int(min(informative.max() + 1 if informative.size else 1, max_bins))
    freqs = ppt_freqs(len(times_s), dt_s, opts, spectra.shape[1])
    return PhaseTable(grid, spectra[:, 1 : k + 1], freqs[1 : k + 1])


def _segment_fit(
    p: np.ndarray, wts: np.ndarray, table: np.ndarray, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best point on the segment table[a] -> table[b] per pixel: (t in [0, 1], cost, slope)."""
    ta, tb = table[a], table[b]
    d = tb - ta
    den = np.einsum("ij,ij->i", wts, d * d)
    t = np.einsum("ij,ij->i", wts, (p - ta) * d) / np.where(den > 0, den, 1.0)
    t = np.clip(t, 0.0, 1.0)
    r = p - ta - t[:, None] * d
    return t, np.einsum("ij,ij->i", wts, r * r), den


def _fit_block(
    p: np.ndarray, wts: np.ndarray, table: PhaseTable
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thickness, 1-sigma and residual rms of pixels ``p`` (m, k) with weights ``wts``."""
    lut = table.phase_rad
    grid = table.thicknesses_m
    cost = (
        np.einsum("ij,ij->i", wts, p * p)[:, None] - 2.0 * (wts * p) @ lut.T + wts @ (lut * lut).T
    )
    j = np.argmin(cost, axis=1)
    # The pixel's phase on the 2 pi branch of its best entry (no-op unless phases wrap).
    p = lut[j] + wrap_phase(p - lut[j])
    last = grid.size - 1
    lo, hi = np.maximum(j - 1, 0), np.minimum(j + 1, last)
    t_lo, c_lo, d_lo = _segment_fit(p, wts, lut, lo, j)
    t_hi, c_hi, d_hi = _segment_fit(p, wts, lut, j, hi)
    use_lo = c_lo < c_hi
    z = np.where(
        use_lo, grid[lo] + t_lo * (grid[j] - grid[lo]), grid[j] + t_hi * (grid[hi] - grid[j])
    )
    res = np.where(use_lo, c_lo, c_hi)
    dz = np.where(use_lo, grid[j] - grid[lo], grid[hi] - grid[j])
    sens = np.where(use_lo, d_lo, d_hi) / np.where(dz > 0, dz, 1.0) ** 2  # sum w (dphi/dz)^2
    dof = max(p.shape[1] - 1, 1)
    std = np.sqrt(res / dof / np.where(sens > 0, sens, np.inf))
    wsum = wts.sum(axis=1)
    return z, std, np.sqrt(res / np.where(wsum > 0, wsum, 1.0))


def _matched_table(result: PPTResult, table: PhaseTable) -> PhaseTable:
    """``table`` cut to the bins the PPT result holds, checked to be the same bins."""
    k = min(table.freqs_hz.size, result.freqs_hz.size - 1)  # a PPT cut by max_freq_hz is fine
    if k < 2:
        raise AnalysisError("the PPT result holds fewer than 2 non-DC bins for the fit")
    table = PhaseTable(table.thicknesses_m, table.phase_rad[:, :k], table.freqs_hz[:k])
    if not np.allclose(result.freqs_hz[1 : k + 1], table.freqs_hz):
        raise AnalysisError(
            "phase table frequencies do not match the PPT result: build the table with the same "
            "window length, frame interval, zero padding and window"
        )
    return table


def model_thickness(
    result: PPTResult,
    table: PhaseTable,
    *,
    limits: ThicknessLimits | None = None,
    pixels_per_block: int = 16384,
    target_rel_std: float = 0.03,
) -> ThicknessMap:
    """Per-pixel thickness by matching the phase spectrum against ``table``.

    The weights are the pixel's squared amplitude per bin (phase noise is sigma_F / A for
    white temperature noise), so the minimum is a maximum-likelihood fit; the reduced
    chi-square sets the noise, and ``std_m`` is the linearised 1-sigma. ``confidence`` is
    ``1 / (1 + (std / (target_rel_std * z))^2)``: 0.5 when the 1-sigma equals the target.
    """
    lim = limits or ThicknessLimits()
    table = _matched_table(result, table)
    k = table.freqs_hz.size
    _, h, w = result.phase.shape
    phase = result.phase[1 : k + 1].reshape(k, -1)
    mid = table.phase_rad[table.phase_rad.shape[0] // 2]
    amp = result.amplitude[1 : k + 1].reshape(k, -1)
    n = h * w
    z, std, rms = np.empty(n), np.empty(n), np.empty(n)
    for i0 in range(0, n, pixels_per_block):
        sl = slice(i0, min(i0 + pixels_per_block, n))
        p = phase[:, sl].T.astype(np.float64)
        p = mid + wrap_phase(p - mid)  # coarse branch: the mid-table spectrum
        a = amp[:, sl].T.astype(np.float64)
        wts = a * a / np.maximum((a * a).sum(axis=1, keepdims=True), 1e-300)
        z[sl], std[sl], rms[sl] = _fit_block(p, wts, table)
    grid = table.thicknesses_m
    span = grid[1] - grid[0]
    reasons = np.zeros(n, dtype=np.uint8)
    reasons[z <= grid[0] + 1e-3 * span] = Reason.TABLE_LOW
    reasons[z >= grid[-1] - 1e-3 * (grid[-1] - grid[-2])] = Reason.TABLE_HIGH
    flags, reasons = limit_flags(z, lim, reasons)
    with np.errstate(divide="ignore", invalid="ignore"):
        confidence = 1.0 / (1.0 + (std / (target_rel_std * z)) ** 2)
    bad = reasons >= Reason.NO_CONTRAST
    confidence = np.where(bad, 0.0, np.nan_to_num(confidence))
    z = np.where(bad, np.nan, z)
    params = {"grid_min_m": float(grid[0]), "grid_max_m": float(grid[-1])}
    params |= {"grid_size": int(grid.size), "bins": int(k)}
    params |= {
        "max_freq_hz": float(table.freqs_hz[-1]),
        "median_residual_rad": float(np.median(rms)),
    }
    return ThicknessMap(
        thickness_m=z.reshape(h, w),
        confidence=confidence.reshape(h, w),
        flags=flags.reshape(h, w),
        reasons=reasons.reshape(h, w),
        method="model",
        std_m=std.reshape(h, w),
        params=params,
    )
