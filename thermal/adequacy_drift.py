"""Thickness drift: do the onset and the approach of the rear wall call for the same wall?

A 1-D slab's curve carries its thickness in two places: the *onset* (where the rear wall first
pulls the curve off the semi-infinite one) and the *approach* (where it settles on the
plateau). For a slab of the modelled material both read the same wall. A wall the model does
not describe reads two walls: a resin skin of half the wall or more on a faster host fits a
slab of another diffusivity to 0.2-2 % of the curve, under the residual tolerance (only the
diffusivity given: a one-layer curve depends on L^2 / alpha alone, so no amplitude or plateau
level tells the two apart), yet its onset reads a thicker wall than its approach.

Linearised about the checked wall, per time bin ``k`` of the pooled neighbourhood:
``u_k = sum r / sum A g`` (the relative residual, as the pooled test) and
``s_k = sum A z dg/dz / sum A g`` (the relative sensitivity ``d ln g / d ln z``, 1 while the
wall is semi-infinite, 0 on the plateau of a flash). Within each half of the sensitivity's
swing (onset: ``s`` above the midpoint of its range; approach: the rest, at least the last two
bins) ``u = a + b s`` is fitted time-uniformly (a bin weighs by its frames, as the residual
tests; ``a`` the half's own amplitude); ``b`` is that half's correction to ``ln z``. The drift
is ``D = b_onset - b_approach``, its variance from the bins' noise variances (the pooled
test's). Bins within three pulse lengths of the heating start are left out by the caller: the
model's square pulse is not the lamp's, and no thickness changes that part of the curve.

Refused: ``|D| - z_fa sigma_D > MAX_DRIFT`` (``z_fa`` the adequacy's false-accept quantile):
the data show a drift beyond the tolerance. This is a detection test and, unlike the pooled
residual test (which stays the noise-proof one), it weakens with noise: an equivalence form
refused the one-layer 0.8 mm walls at 10 Hz and single 50 mK pixels (too few onset frames to
bound the drift).

:data:`MAX_DRIFT` (5 %, the lateral check's share) sits above the drift of the model errors
the project accepts on walls it reads right: a 24-cell finite-difference plate (its front face
a cell centre, +1.5 % wall) drifts 1.2-1.8 % (p5-p95), one-layer walls of the exact solution
-2.3 to 0.6 %, Simulation_Data1's FE laminate (1.300 mm) has 15 % of its pixels above it
(most near its defect; its "ok" share 88 -> 84.5 %, median 1.2992 mm). Measured on the
two-layer walls of tests/thermal/test_adequacy_held_out.py (50 mK, 9 x 9 px): 8 % median
drift for a 2.0 mm skin of a 2.8 mm wall (40 % of it stays "ok" at 5.2 mm: its drift is not
shown above 5 %), 22-44 % for 1.4 / 2.8 and 2.0 / 3.9 mm (refused).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_DRIFT", "drift_refused", "thickness_drift"]

MAX_DRIFT = 0.05
# Least leverage (sum of w (s - mean s)^2, w the bins' frame shares) of a half: below, the half
# holds no thickness information (a record too short for the approach, or too coarse a start).
_MIN_LEVERAGE = 1e-6


def _half_slope(
    u: np.ndarray, s: np.ndarray, v: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weighted slope of ``u`` on ``s`` (K, ...) with weights ``w`` (0 outside the half):
    (slope, its variance from ``v``, leverage)."""
    wsum = w.sum(axis=0)
    safe = np.where(wsum > 0, wsum, 1.0)
    s_bar = (w * s).sum(axis=0) / safe
    ds = s - s_bar
    lev = (w * ds * ds).sum(axis=0)
    lev_safe = np.where(lev > _MIN_LEVERAGE * np.maximum(wsum, 1e-300), lev, np.inf)
    h = w * ds / lev_safe  # slope = sum h u: the linear weights of each bin
    return (h * u).sum(axis=0), (h * h * v).sum(axis=0), lev_safe


def thickness_drift(
    u: np.ndarray, s: np.ndarray, v: np.ndarray, counts: np.ndarray, valid: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Drift ``D`` (h, w) and its 1-sigma (h, w) (see the module docstring).

    ``u``, ``s``, ``v`` (K, h, w): pooled relative residual, relative sensitivity and the
    relative noise variance of ``u`` per bin; ``counts`` (K,) frames per bin; ``valid``
    (K, h, w) bins with model signal. NaN where a half holds no thickness information.
    """
    w = np.where(valid, counts[:, None, None], 0.0)
    w = w / np.maximum(w.sum(axis=0), 1.0)
    s_in = np.where(valid, s, np.nan)
    with np.errstate(invalid="ignore"):
        mid = 0.5 * (
            np.nanmax(s_in, axis=0, initial=-np.inf) + np.nanmin(s_in, axis=0, initial=np.inf)
        )
        # A record that ends early in the approach: its last two bins are the approach (the
        # log-spaced bins are long there; one bin alone has no slope).
        second = np.sort(s_in, axis=0)[min(1, s.shape[0] - 1)]  # NaN sorts last
        onset = valid & (s > np.fmax(mid, second)[None])
    b_on, var_on, lev_on = _half_slope(u, s, v, np.where(onset, w, 0.0))
    b_ap, var_ap, lev_ap = _half_slope(u, s, v, np.where(valid & ~onset, w, 0.0))
    informative = np.isfinite(lev_on) & np.isfinite(lev_ap) & np.isfinite(mid)
    drift = np.where(informative, b_on - b_ap, np.nan)
    sigma = np.where(informative, np.sqrt(var_on + var_ap), np.nan)
    return drift, sigma


def drift_refused(
    u: np.ndarray,
    s: np.ndarray,
    v: np.ndarray,
    counts: np.ndarray,
    valid: np.ndarray,
    max_drift: float | None,
    z_fa: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`thickness_drift` and where it is shown above ``max_drift`` at ``z_fa`` sigma
    ((h, w) bool; nothing when ``max_drift`` is None or a half holds no information)."""
    drift, sigma = thickness_drift(u, s, v, counts, valid)
    if max_drift is None:
        return drift, np.zeros(drift.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        return drift, np.asarray(np.abs(drift) - z_fa * sigma > max_drift)
