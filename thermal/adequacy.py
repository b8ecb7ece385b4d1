"""Model-adequacy check: does the 1-D model at the estimated thickness describe the pixel?

A phase fit always returns a number; whether the model it came from describes the record is a
separate question, answered here in the time domain. For each pixel with a thickness, the
model curve ``g(t; z)`` (interpolated between the curves of a thickness grid) is scaled by the
amplitude ``A`` (the absorbed energy, unknown per pixel: the mean of ``T / g``) and the
residual ``r = T - A g`` is judged twice:

1. **Per pixel** (unchanged rule): ``misfit = rms(T / (A g) - 1)`` above ``max_misfit`` and
   above ``noise_factor`` times the pixel's relative noise fails the pixel.
2. **Pooled, an equivalence test that cannot weaken with noise.** The residual is summed in
   ``K`` log-spaced time bins and pooled over the ``pool_px`` x ``pool_px`` neighbourhood of
   each pixel (its neighbours with a thickness): ``U_k = sum r / sum A g`` is the
   neighbourhood's systematic relative residual in bin ``k``, ``V_k`` its noise variance
   (white temporal noise plus the cold-frame mean every frame shares). Under a systematic
   relative misfit ``s`` in every bin, ``Q = sum U_k^2 / V_k`` is non-central chi-square
   with ``K`` degrees of freedom and ``lambda = sum s^2 / V_k``. A pixel is accepted only
   when ``Q`` lies below the ``false_accept`` quantile of that distribution at
   ``s = max_misfit``: a model that misses the data by ``max_misfit`` or more is accepted
   with probability at most ``false_accept`` (1e-3), whatever the noise. More noise makes the
   test *stricter* (the data no longer show the model fits), never laxer: noisy pixels the
   model does describe become ``unresolved`` instead of ``ok``.
3. **Thickness drift** (:mod:`thermal.adequacy_drift`, the same pooled bins): a pixel whose
   rear wall's onset and approach are shown to read walls more than ``max_drift`` apart is
   refused (a detection test: it catches walls that fit the residual tests, not noise).

Uncertainty: ``sigma_m`` is the thickness 1-sigma from the noise (the time-domain Fisher
information of ``A dg/dz`` with ``A`` free) combined with the bound a systematic residual of
the neighbourhood's size puts on the thickness (Cauchy-Schwarz: ``|dz| <= |r| / |A dg/dz|``).

Signal: :func:`signal_to_noise` is the largest 5-frame mean of the rise over the pixel's
noise. Below ``MIN_SNR`` (5) the pixel has no signal (background, an unheated or unseen
spot): it gets no thickness and no defect call, whatever its fit says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.stats import norm

from thermal.adequacy_drift import MAX_DRIFT, drift_refused
from thermal.errors import AnalysisError
from thermal.thickness.forward import Forward, forward_curve

__all__ = [
    "FALSE_ACCEPT",
    "MAX_DRIFT",
    "MIN_SNR",
    "POOL_PX",
    "Adequacy",
    "model_adequacy",
    "signal_to_noise",
    "temporal_noise",
]

_PIXELS_PER_BLOCK = 8192
# A 5-frame mean of pure noise peaks near 1.6 sigma over a few hundred frames (sigma / sqrt 5
# times ~3.5); 5 sigma is signal, with margin for non-Gaussian noise.
MIN_SNR = 5.0
_SIGNAL_FRAMES = 5
# Pooled test: neighbourhood side (px), time bins, stated false-accept rate at max_misfit.
POOL_PX = 9
_TIME_BINS = 16
FALSE_ACCEPT = 1e-3
# Relative noise variance floor of a bin (a noise-free record still has rounding).
_MIN_REL_VAR = 1e-12


def _row_chunks(shape: tuple[int, ...]) -> range:
    """Row starts of chunks of about ``_PIXELS_PER_BLOCK`` pixels (whole rows)."""
    rows = max(1, _PIXELS_PER_BLOCK // max(int(shape[2]), 1))
    return range(0, int(shape[1]), rows)


def _chunk_noise(chunk: np.ndarray) -> np.ndarray:
    # time as the contiguous axis: the same medians, ~25 % faster than along axis 0
    by_pixel = np.ascontiguousarray(chunk.reshape(chunk.shape[0], -1).T)
    d2 = np.diff(by_pixel, 2, axis=1)
    noise = 1.4826 * np.median(np.abs(d2), axis=1) / np.sqrt(6.0)
    return np.asarray(noise.reshape(chunk.shape[1:]))


def temporal_noise(frames: np.ndarray) -> np.ndarray:
    """Robust temporal noise (h, w) K of ``frames`` (n, h, w): 1.4826 MAD of the second
    differences / sqrt(6) (a smooth rise leaves the second differences alone). By chunks of
    rows: the float64 copies are a chunk's, not the record's."""
    out = np.empty(frames.shape[1:])
    rows = _row_chunks(frames.shape)
    for r0 in rows:
        chunk = np.asarray(frames[:, r0 : r0 + rows.step], dtype=np.float64)
        out[r0 : r0 + chunk.shape[1]] = _chunk_noise(chunk)
    return out


def signal_to_noise(frames: np.ndarray, noise_k: np.ndarray | None = None) -> np.ndarray:
    """Largest 5-frame mean of the rise over the temporal noise, (h, w) float64.

    ``frames`` (n, h, w) K is the rise above the cold frames (n >= 5); ``noise_k`` (h, w) K
    its :func:`temporal_noise` when already computed. By chunks of rows (the cumulative sums
    of the whole record in float64 were 6x its float32 size).
    """
    if frames.shape[0] < _SIGNAL_FRAMES:
        raise AnalysisError(f"the signal check needs >= {_SIGNAL_FRAMES} frames")
    out = np.empty(frames.shape[1:])
    rows = _row_chunks(frames.shape)
    for r0 in rows:
        data = np.asarray(frames[:, r0 : r0 + rows.step], dtype=np.float64)
        c = np.cumsum(np.concatenate([np.zeros((1, *data.shape[1:])), data]), axis=0)
        means = (c[_SIGNAL_FRAMES:] - c[:-_SIGNAL_FRAMES]) * (1.0 / _SIGNAL_FRAMES)
        rows_noise = _chunk_noise(data) if noise_k is None else noise_k[r0 : r0 + data.shape[1]]
        out[r0 : r0 + data.shape[1]] = means.max(axis=0) / (rows_noise + 1e-12)
    return out


@dataclass(frozen=True)
class Adequacy:
    """Per-pixel result of :func:`model_adequacy`.

    Attributes
    ----------
    misfit : ndarray, shape (h, w), float64 — rms relative residual; NaN without thickness
    noise_k : ndarray, shape (h, w), float64 — temporal noise, K (robust)
    amplitude : ndarray, shape (h, w), float64 — least-squares scale of the model curve
    fails : ndarray, shape (h, w), bool — either residual test refuses the pixel
    pooled_misfit : ndarray (h, w) or None — systematic relative residual of the pixel's
        neighbourhood (noise removed; the pooled test's estimate), NaN without thickness
    pooled_fails : ndarray (h, w) bool or None — the pooled test alone refuses the pixel
    sigma_m : ndarray (h, w) or None — thickness 1-sigma, m (noise and systematic residual)
    drift : ndarray (h, w) or None — onset-minus-approach ln-thickness of the neighbourhood
        (:mod:`thermal.adequacy_drift`), NaN without thickness or information
    drift_fails : ndarray (h, w) bool or None — the drift test refuses a pixel both residual
        tests accept (kept out of ``fails``: defect depths use those, as before)
    """

    misfit: np.ndarray
    noise_k: np.ndarray
    amplitude: np.ndarray
    fails: np.ndarray
    pooled_misfit: np.ndarray | None = None
    pooled_fails: np.ndarray | None = None
    sigma_m: np.ndarray | None = None
    drift: np.ndarray | None = None
    drift_fails: np.ndarray | None = None


def _curves(forward: Forward, grid_m: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    # memoised per curve: every view of an inspection checks against the same ones
    return np.stack([forward_curve(forward, float(z), times_s) for z in grid_m])


def _time_bins(n: int) -> np.ndarray:
    """Bin index (n,) of each frame: log-spaced in frame number (early bins short)."""
    k = min(_TIME_BINS, max(n // 4, 1))
    edges = np.unique(np.round(np.geomspace(1, n + 1, k + 1)).astype(int) - 1)
    edges[-1] = n
    return np.asarray(np.searchsorted(edges, np.arange(n), side="right") - 1)


@dataclass(frozen=True)
class _Block:
    """Per-pixel terms of one block of pixels (p,) or (p, K)."""

    misfit: np.ndarray
    amplitude: np.ndarray
    rel_noise: np.ndarray
    resid_bins: np.ndarray  # (p, K) sum of r per bin, K
    model_bins: np.ndarray  # (p, K) sum of A g per bin, K
    sens_bins: np.ndarray  # (p, K) sum of A z dg/dz per bin (d/d ln z), K
    model_norm: np.ndarray  # |A g|, K
    sens_norm: np.ndarray  # |A dg/dz| with A free, K / m


def _block_terms(
    data: np.ndarray,
    z: np.ndarray,
    noise: np.ndarray,
    grid: np.ndarray,
    curves: np.ndarray,
    bins: np.ndarray,
) -> _Block:
    """Terms of pixels ``data`` (p, n) at walls ``z`` (p,), curves interpolated from
    ``curves`` (m, n) on ``grid`` (m,)."""
    zc = np.clip(z, grid[0], grid[-1])
    j = np.clip(np.searchsorted(grid, zc) - 1, 0, grid.size - 2)
    t = ((zc - grid[j]) / (grid[j + 1] - grid[j]))[:, None]
    # The (p, n) terms in place (the same arithmetic as the plain expressions, a third of
    # the (p, n) temporaries: this was the adequacy check's largest cost on a twin view).
    lo, hi = curves[j], curves[j + 1]
    g = (1.0 - t) * lo
    g += t * hi
    dg = np.subtract(hi, lo, out=hi)
    dg /= (grid[j + 1] - grid[j])[:, None]
    # Relative to the model, sample by sample: the ratio T / g is the pixel's unknown
    # energy wherever the model holds, so its spread is the misfit (uniform in time, so
    # the late frames, where losses and lateral flow show, count as much as the peak).
    late = g > 1e-9 * g.max(axis=1, keepdims=True)
    early = ~late
    safe = np.where(late, g, 1.0)
    # Means over the late samples: sums with 0 elsewhere over their count, which is what
    # nanmean of NaN-elsewhere arrays computes (same values), without its NaN passes.
    count = late.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.divide(data, safe)
        np.copyto(rel, 0.0, where=early)
        a = rel.sum(axis=1) / count  # the ratio's mean
        rel /= a[:, None]
        rel -= 1.0
        np.copyto(rel, 0.0, where=early)
        misfit = np.sqrt(np.multiply(rel, rel, out=rel).sum(axis=1) / count)
        rel_noise = np.abs(np.multiply(a[:, None], safe, out=safe), out=safe)
        np.divide(noise[:, None], rel_noise, out=rel_noise)
        np.copyto(rel_noise, 0.0, where=early)
        np.multiply(rel_noise, rel_noise, out=rel_noise)
        noise_rms = np.sqrt(rel_noise.sum(axis=1) / count)
    m = np.multiply(a[:, None], g, out=g)
    np.copyto(m, 0.0, where=early)
    r = np.subtract(data, m, out=rel)
    np.copyto(r, 0.0, where=early)
    k = int(bins.max()) + 1
    onehot = np.zeros((bins.size, k))
    onehot[np.arange(bins.size), bins] = 1.0
    sens = np.multiply(a[:, None], dg, out=dg)
    np.copyto(sens, 0.0, where=early)
    sens_bins = (sens @ onehot) * z[:, None]
    gg = np.einsum("ij,ij->i", m, m)
    along = (np.einsum("ij,ij->i", sens, m) / np.where(gg > 0, gg, 1.0))[:, None] * m
    sens_perp = np.subtract(sens, along, out=sens)
    return _Block(
        misfit=misfit,
        amplitude=a,
        rel_noise=noise_rms,
        resid_bins=r @ onehot,
        model_bins=m @ onehot,
        sens_bins=sens_bins,
        model_norm=np.sqrt(gg),
        sens_norm=np.sqrt(np.einsum("ij,ij->i", sens_perp, sens_perp)),
    )


@dataclass(frozen=True)
class _Pooled:
    """Per-bin sums of each pixel's neighbourhood (K, h, w): relative residual ``u``, its
    noise variance ``v``, relative sensitivity ``s``; ``valid`` where the model has signal."""

    u: np.ndarray
    v: np.ndarray
    s: np.ndarray
    valid: np.ndarray


def _pool_bins(
    t: _PixelTerms, has_z: np.ndarray, counts: np.ndarray, cold_frames: int | None, pool_px: int
) -> _Pooled:
    """The per-bin sums of ``t`` (0 where no thickness) pooled over each neighbourhood;
    ``has_z`` (h, w) the pixels with a thickness, ``counts`` (K,) frames per bin."""
    k, (h, w) = counts.size, has_z.shape

    def pool(a: np.ndarray) -> np.ndarray:
        return np.asarray(ndimage.uniform_filter(a, size=pool_px, mode="constant") * pool_px**2)

    r_sum, m_sum, s_sum = (
        np.stack([pool(a[i]) for i in range(k)])
        for a in (t.resid.reshape(k, h, w), t.model.reshape(k, h, w), t.sens.reshape(k, h, w))
    )
    v_sum = pool(np.where(has_z, t.noise.reshape(h, w) ** 2, 0.0))
    # Per bin: n_k white samples, and the cold-frame mean subtracted from every frame.
    shared = counts**2 / cold_frames if cold_frames else np.zeros(k)
    var_k = (counts + shared)[:, None, None] * v_sum[None]
    valid = np.abs(m_sum) > 0
    m_safe = np.where(valid, m_sum, 1.0)
    v = np.maximum(var_k / m_safe**2, _MIN_REL_VAR)
    return _Pooled(u=r_sum / m_safe, v=v, s=s_sum / m_safe, valid=valid)


def _pooled(
    bins: _Pooled, counts: np.ndarray, max_misfit: float, false_accept: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pooled test per pixel: (refused (h, w) bool, systematic relative residual (h, w))."""
    u, v = bins.u, bins.v
    # Time-uniform weights (as the per-pixel misfit): a bin counts by its frames.
    wk = np.where(bins.valid, counts[:, None, None], 0.0)
    wk = wk / np.maximum(wk.sum(axis=0), 1.0)
    s2 = (wk * (u * u - v)).sum(axis=0)  # unbiased systematic mean square
    # Its spread when every bin misses by exactly max_misfit (the boundary of "adequate").
    spread = np.sqrt((wk * wk * (2.0 * v * v + 4.0 * max_misfit**2 * v)).sum(axis=0))
    refused = s2 + float(norm.isf(false_accept)) * spread > max_misfit**2
    return np.asarray(refused), np.sqrt(np.maximum(s2, 0.0))


@dataclass(frozen=True)
class _PixelTerms:
    """Every pixel's terms (``_Block``'s, gathered; NaN / 0 where no thickness)."""

    misfit: np.ndarray
    amplitude: np.ndarray
    noise: np.ndarray
    above_noise: np.ndarray
    resid: np.ndarray  # (k, p)
    model: np.ndarray  # (k, p)
    sens: np.ndarray  # (k, p): sum of A z dg/dz per bin
    model_norm: np.ndarray
    sens_norm: np.ndarray


def _pixel_terms(
    flat: np.ndarray,
    z: np.ndarray,
    grid: np.ndarray,
    curves: np.ndarray,
    bins: np.ndarray,
    noise_factor: float,
    noise_k: np.ndarray | None = None,
) -> _PixelTerms:
    """The per-pixel terms block by block (bounded float64 copies of the record); the
    temporal noise (p,) from ``noise_k`` when given (the same frames' :func:`temporal_noise`)."""
    k = int(bins.max()) + 1
    misfit, amp = np.full(z.size, np.nan), np.full(z.size, np.nan)
    noise = np.zeros(z.size)
    above_noise = np.zeros(z.size, dtype=bool)
    resid, model, sens = np.zeros((k, z.size)), np.zeros((k, z.size)), np.zeros((k, z.size))
    model_norm, sens_norm = np.full(z.size, np.nan), np.full(z.size, np.nan)
    for i0 in range(0, z.size, _PIXELS_PER_BLOCK):
        sl = slice(i0, min(i0 + _PIXELS_PER_BLOCK, z.size))
        # (p, n), time contiguous: the medians and row reductions below run along it
        block = np.ascontiguousarray(np.asarray(flat[:, sl], dtype=np.float64).T)
        if noise_k is None:
            d2 = np.diff(block, 2, axis=1)
            noise[sl] = 1.4826 * np.median(np.abs(d2), axis=1) / np.sqrt(6.0)
        else:
            noise[sl] = noise_k[sl]
        ok = np.isfinite(z[sl])
        if not ok.any():
            continue
        idx = np.flatnonzero(ok) + i0
        b = _block_terms(block[ok], z[sl][ok], noise[sl][ok], grid, curves, bins)
        misfit[idx], amp[idx] = b.misfit, b.amplitude
        above_noise[idx] = b.misfit > noise_factor * b.rel_noise
        resid[:, idx], model[:, idx] = b.resid_bins.T, b.model_bins.T
        sens[:, idx] = b.sens_bins.T
        model_norm[idx], sens_norm[idx] = b.model_norm, b.sens_norm
    return _PixelTerms(misfit, amp, noise, above_noise, resid, model, sens, model_norm, sens_norm)


def model_adequacy(
    frames: np.ndarray,
    times_s: np.ndarray,
    thickness_m: np.ndarray,
    forward: Forward,
    grid_m: np.ndarray,
    *,
    max_misfit: float = 0.02,
    noise_factor: float = 3.0,
    pool_px: int = POOL_PX,
    false_accept: float = FALSE_ACCEPT,
    cold_frames: int | None = None,
    noise_k: np.ndarray | None = None,
    max_drift: float | None = MAX_DRIFT,
    drift_after_s: float = 0.0,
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
    max_misfit : float
        Relative residual the model may leave (per pixel, and the pooled test's tolerance).
    noise_factor : float
        Per-pixel rule: the residual must also exceed this many times the relative noise.
    pool_px : int
        Side of the neighbourhood the pooled test sums over, px (1: each pixel alone).
    false_accept : float
        Probability that the pooled test accepts a model missing by ``max_misfit``.
    cold_frames : int, optional
        Cold frames averaged into the subtracted level (their noise is shared by all frames).
    noise_k : ndarray, shape (h, w), optional
        :func:`temporal_noise` of ``frames`` when the caller has it (not computed again).
    max_drift : float or None
        Thickness drift (:mod:`thermal.adequacy_drift`) the pooled neighbourhood may show
        between the onset and the approach of its rear wall; None: not checked.
    drift_after_s : float
        Time bins starting earlier than this (s since the heating start) are left out of the
        drift: the caller's pulse-shape horizon (the model's square pulse is not the lamp's).
    """
    n, h, w = frames.shape
    grid = np.asarray(grid_m, dtype=np.float64)
    if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0):
        raise AnalysisError("adequacy grid must be >= 2 increasing thicknesses")
    if pool_px < 1 or not 0 < false_accept < 1:
        raise AnalysisError("adequacy needs pool_px >= 1 and 0 < false_accept < 1")
    curves = _curves(forward, grid, times_s)
    bins = _time_bins(n)
    k = int(bins.max()) + 1
    z = thickness_m.reshape(-1)
    known = None if noise_k is None else np.asarray(noise_k, dtype=np.float64).reshape(-1)
    t = _pixel_terms(frames.reshape(n, -1), z, grid, curves, bins, noise_factor, known)
    has_z = np.isfinite(z).reshape(h, w)
    counts = np.bincount(bins, minlength=k).astype(np.float64)
    pooled = _pool_bins(t, has_z, counts, cold_frames, pool_px)
    refused, systematic = _pooled(pooled, counts, max_misfit, false_accept)
    refused &= has_z
    systematic = np.where(has_z, systematic, np.nan)
    late = np.asarray(times_s)[np.searchsorted(bins, np.arange(k))] >= drift_after_s
    drift, drifts = drift_refused(
        pooled.u,
        pooled.s,
        pooled.v,
        counts,
        pooled.valid & late[:, None, None],
        max_drift,
        float(norm.isf(false_accept)),
    )
    drift, drifts = np.where(has_z, drift, np.nan), drifts & has_z
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = np.hypot(t.noise, systematic.ravel() * t.model_norm) / t.sens_norm
    fails = (t.above_noise & (t.misfit > max_misfit)).reshape(h, w) | refused
    return Adequacy(
        misfit=t.misfit.reshape(h, w),
        noise_k=t.noise.reshape(h, w),
        amplitude=t.amplitude.reshape(h, w),
        fails=fails,
        pooled_misfit=systematic,
        pooled_fails=refused,
        sigma_m=np.where(has_z.ravel(), sigma, np.nan).reshape(h, w),
        drift=drift,
        drift_fails=drifts & ~fails,
    )
