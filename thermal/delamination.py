"""Delaminations found by their contrast against the sound neighbourhood; depth from its shape.

A delamination is a thin gap under the surface: it does not describe a wall of its depth (the
1-D thickness fit reads its partly transparent gap and the heat flowing round its rim as a
model misfit), but it holds the heat above it, so the surface over it cools more slowly than
the sound wall around it once the heat has reached its depth. The detection needs no model of
the defect:

1. **Images.** The log-log slope d ln T / d ln t of each pixel's rise, the least-squares slope
   over every frame of an octave [t, 2 t] of time since the heating start, at log-spaced t.
   The slope does not depend on the absorbed flux or the emissivity (they scale T), so every
   sound pixel of one laminate reads the same slope at the same time. Its 1-sigma per pixel
   is propagated from the record's own temporal noise (the cold frames' scatter, pooled over
   the judged pixels) through the least-squares weights: ``sigma / T`` per frame.
2. **Sound neighbourhood.** Each pixel is compared with the inverse-variance weighted mean
   slope of the pixels of its own group (``groups``: pixels sharing one laminate, e.g. one
   nominal wall) in a ring around it (``ring_px``), where there are enough of them, else
   with its group's weighted median over the view. z = (slope - level) / its 1-sigma (the
   pixel's and the level's in quadrature); positive towards a delamination.
3. **Regions.** z is averaged over a Gaussian of ``smoothing_px`` (renormalised to unit
   variance under white noise, so a defect of a few pixels adds up; then divided by its
   robust spread over the view where that is wider) and the largest over the images is kept
   per pixel. A region is a connected set above ``region_z``, cut at half its peak, whose
   peak reaches the Bonferroni threshold of ``false_alarm_rate`` false regions per view over every judged
   pixel and every image (conservative: neighbouring pixels and overlapping windows are
   counted as independent looks).

Depth (with a ``depth_model``): the mean log rise of the region's core (``depth_core``) minus that of the sound ring around
it is fitted, over the whole record, by a constant (flux and emissivity) plus a free scale
>= 0 times the 1-D log contrast of a gap at depth d in the group's laminate (the caller's
model: its stack, losses, heating and the gap's assumed opening), d on a grid. The scale takes
what the 1-D model cannot know (the heat flowing round a gap of finite size lowers the
contrast); the depth is the time structure. It depends on the assumed opening: on the quick
demo's views a 20 um gap model reads the 50 um gap's 0.8 mm about 25 % deeper, a 100 um one
about 25 % shallower (the opening and the depth both set when the contrast grows).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.special import ndtri

from thermal.errors import AnalysisError

__all__ = [
    "DEPTH_GRID_M",
    "DelaminationMap",
    "DelaminationOptions",
    "DelaminationRegion",
    "bonferroni_z",
    "detect_delaminations",
    "slope_images",
]

# (group, gap depth m or None for the sound wall, times s) -> the 1-D front-face rise (n,) of
# that group's laminate (any scale), or None where no gap can sit at that depth
DepthModel = Callable[[int, float | None, np.ndarray], np.ndarray | None]
# depths the fit tries, m (below the 0.11 mm paint to an 8 mm wall; the model refuses those
# outside its stack)
DEPTH_GRID_M = tuple(float(d) for d in np.geomspace(0.15e-3, 8e-3, 40))


@dataclass(frozen=True)
class DelaminationOptions:
    """Parameters of the rule in the module docstring (pixels, seconds)."""

    images: int = 24  # log-spaced window starts
    ratio: float = 2.0  # one octave of time per window
    earliest_s: float = 0.0  # first window start after the heating start
    # inner, outer radius of the sound neighbourhood: beyond a few-pixel defect's own blur,
    # near enough that its wall is the pixel's (set for the quick twin's ~5 mm pixels)
    ring_px: tuple[float, float] = (3.0, 8.0)
    min_ring_pixels: int = 8
    smoothing_px: float = 1.0
    region_z: float = 3.0
    false_alarm_rate: float = 0.01  # false regions per view on a sound record
    min_pixels: int = 2
    min_snr: float = 5.0  # a pixel is judged when its peak rise is this many sigma
    # The depth is fitted on the region's pixels within this share of its peak score: those
    # over the gap's middle, where the 1-D model holds best (at its rim the heat flows round
    # it and the contrast fades early, which reads shallower). Compared on the quick demo's
    # seeds 0 and 1 (the five views that record the gap in 3-D): 0.5 (the whole region) reads
    # 0.55-0.83 mm for 0.8, 0.75 reads 0.65-0.83 mm.
    depth_core: float = 0.75


@dataclass(frozen=True)
class DelaminationRegion:
    """One found region: pixels, centroid (x, y) px, peak z, depth (m; None without a depth
    model or unresolved) and contrast_scale, its log contrast over the 1-D gap's (lateral
    flow round a gap of finite size lowers it below 1)."""

    pixels: int
    centroid_px: tuple[float, float]
    peak_z: float
    depth_m: float | None
    contrast_scale: float = 0.0


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class DelaminationMap:
    """Output of :func:`detect_delaminations`.

    defects (h, w) bool; labels (h, w) int32 (0 sound, i + 1 in ``regions[i]``); score (h, w)
    float the smoothed z, largest over the images; judged (h, w) bool the pixels scored;
    threshold the peak z a region needed; sigma_k the pooled temporal noise, K.
    """

    defects: np.ndarray
    labels: np.ndarray
    score: np.ndarray
    judged: np.ndarray
    regions: tuple[DelaminationRegion, ...]
    threshold: float
    sigma_k: float


def _windows(t: np.ndarray, count: int, ratio: float) -> list[tuple[int, int]]:
    """(first, last) frame of each window [t_i, ratio t_i], log-spaced t_i, >= 3 frames."""
    last_start = t[-1] / ratio
    starts = np.geomspace(t[0], max(last_start, t[0]), count)
    out: list[tuple[int, int]] = []
    for s in starts:
        a = int(np.searchsorted(t, s * (1 - 1e-9)))
        b = int(np.searchsorted(t, ratio * s * (1 + 1e-9), side="right")) - 1
        if b - a >= 2 and (not out or out[-1] != (a, b)):
            out.append((a, b))
    return out


def slope_images(
    rise: np.ndarray, t: np.ndarray, sigma_k: float, options: DelaminationOptions
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Log-log slopes (m, h, w), their 1-sigma (m, h, w) and window starts (m,) s.

    ``rise`` (n, h, w) K above the cold frames at ``t`` (n,) s > 0 since the heating start;
    ``sigma_k`` the temporal noise of one frame, K. Rises at or below 0.5 sigma are clipped
    there (their slope carries no information; their sigma says so).
    """
    wins = _windows(t, options.images, options.ratio)
    if not wins:
        raise AnalysisError("the delamination images need >= 3 frames in an octave of time")
    floor = 0.5 * sigma_k
    # the weight of each frame's noise: a running mean of 5 frames stands for the true rise
    smooth = ndimage.uniform_filter1d(rise, 5, axis=0, mode="nearest")
    x = np.log(t)
    slopes, sigmas = [], []
    for a, b in wins:
        xs = x[a : b + 1] - x[a : b + 1].mean()
        w = xs / float(xs @ xs)
        y = np.log(np.maximum(rise[a : b + 1], floor))
        slopes.append(np.tensordot(w, y, axes=1))
        inv = 1.0 / np.maximum(smooth[a : b + 1], floor)
        sigmas.append(sigma_k * np.sqrt(np.tensordot(w * w, inv * inv, axes=1)))
    return np.asarray(slopes), np.asarray(sigmas), t[[a for a, _ in wins]]


def _ring_level(
    s: np.ndarray, var: np.ndarray, mask: np.ndarray, opts: DelaminationOptions
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-variance weighted mean (h, w) of ``s`` over ``mask`` pixels in the ring around
    each pixel, its variance (h, w); NaN where the ring holds fewer than
    ``min_ring_pixels``."""
    inner, outer = opts.ring_px
    w = np.where(mask, 1.0 / var, 0.0)
    ws = np.where(mask, s * w, 0.0)
    cnt = mask.astype(np.float64)

    def ring(a: np.ndarray) -> np.ndarray:
        big = ndimage.uniform_filter(a, 2 * int(outer) + 1, mode="constant")
        small = ndimage.uniform_filter(a, 2 * int(inner) + 1, mode="constant")
        return big * (2 * int(outer) + 1) ** 2 - small * (2 * int(inner) + 1) ** 2

    den, num, n = ring(w), ring(ws), ring(cnt)
    ok = (n >= opts.min_ring_pixels - 0.5) & (den > 0)
    level = np.where(ok, num / np.where(ok, den, 1.0), np.nan)
    return level, np.where(ok, 1.0 / np.where(ok, den, 1.0), np.nan)


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    return float(values[order[int(np.searchsorted(cum, 0.5 * cum[-1]))]])


def _z_image(
    s: np.ndarray, sig: np.ndarray, groups: np.ndarray, judged: np.ndarray,
    opts: DelaminationOptions,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """z (h, w) of one slope image against each pixel's sound neighbourhood (0 unjudged) and
    the residual slope - level (h, w)."""
    z, r = np.zeros(s.shape), np.zeros(s.shape)
    var = sig**2
    for g in np.unique(groups[judged]):
        mask = judged & (groups == g)
        level, lvar = _ring_level(s, var, mask, opts)
        far = mask & ~np.isfinite(level)
        if far.any():
            level[far] = _weighted_median(s[mask], 1.0 / var[mask])
            lvar[far] = 1.0 / float((1.0 / var[mask]).sum())
        r[mask] = s[mask] - level[mask]
        z[mask] = r[mask] / np.sqrt(var[mask] + lvar[mask])
    return z, r


def _kernel(sigma_px: float) -> np.ndarray:
    """The 1-D kernel ``ndimage.gaussian_filter`` applies for ``sigma_px`` (default truncate)."""
    r = int(4.0 * sigma_px + 0.5)
    delta = np.zeros(2 * r + 1)
    delta[r] = 1.0
    return np.asarray(ndimage.gaussian_filter1d(delta, sigma_px, mode="constant"))


def _smoothed(z: np.ndarray, judged: np.ndarray, sigma_px: float) -> np.ndarray:
    """Masked Gaussian sum of ``z`` over the judged pixels, over the root of the sum of its
    squared weights: unit variance wherever the pixels' z are independent unit normals."""
    if sigma_px <= 0:
        return np.where(judged, z, 0.0)
    m = judged.astype(np.float64)
    k = _kernel(sigma_px)
    num = ndimage.correlate1d(ndimage.correlate1d(z * m, k, 0, mode="constant"), k, 1,
                              mode="constant")  # fmt: skip
    sq = ndimage.correlate1d(ndimage.correlate1d(m, k * k, 0, mode="constant"), k * k, 1,
                             mode="constant")  # fmt: skip
    return np.where(judged & (sq > 0), num / np.sqrt(np.where(sq > 0, sq, 1.0)), 0.0)


def _pooled(z: np.ndarray, judged: np.ndarray) -> np.ndarray:
    """``z`` over its robust spread (1.4826 MAD) on the judged pixels, when that is wider
    than 1: neighbouring pixels share ring pixels in their levels, so the smoothed z of a
    sound view scatters up to ~20 % wider than unit (measured on the quick demo's views)."""
    v = z[judged]
    spread = 1.4826 * float(np.median(np.abs(v - np.median(v)))) if v.size else 1.0
    return z / max(spread, 1.0)


def bonferroni_z(rate: float, looks: float) -> float:
    """The z a unit normal exceeds with probability ``rate / looks`` (one-sided)."""
    return float(-ndtri(rate / max(looks, 1.0)))


def _regions(score: np.ndarray, opts: DelaminationOptions, peak_min: float) -> np.ndarray:
    """Labels (h, w) int32 of the connected sets above ``region_z`` whose peak reaches
    ``peak_min``, each cut at half its peak (the usual half-maximum sizing: a strong
    contrast's smoothed halo stays above ``region_z`` far past the edge), holding
    ``min_pixels``."""
    labels, n = ndimage.label(score > opts.region_z, structure=np.ones((3, 3)))
    out = np.zeros(score.shape, dtype=np.int32)
    for lab in range(1, n + 1):
        m = labels == lab
        peak = float(score[m].max())
        if peak < peak_min:
            continue
        core, _ = ndimage.label(m & (score >= 0.5 * peak), structure=np.ones((3, 3)))
        top = core[np.unravel_index(np.argmax(np.where(m, score, -np.inf)), score.shape)]
        cut = core == top
        if cut.sum() >= opts.min_pixels:
            out[cut] = int(out.max()) + 1
    return out


def _log_mean(rise: np.ndarray, mask: np.ndarray, sigma_k: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean ln rise (n,) over the ``mask`` pixels and its variance (n,) from the noise."""
    r = rise[:, mask]
    floor = 0.5 * sigma_k
    y = np.log(np.maximum(r, floor)).mean(axis=1)
    smooth = ndimage.uniform_filter1d(r, 5, axis=0, mode="nearest")
    var = (sigma_k**2 / np.maximum(smooth, floor) ** 2).mean(axis=1) / mask.sum()
    return y, var


def _fit_depth(
    contrast: np.ndarray, var: np.ndarray, t: np.ndarray, group: int, model: DepthModel
) -> tuple[float | None, float]:
    """The depth (m) whose 1-D log contrast, times a free scale >= 0 plus a constant, fits
    ``contrast`` (n,) of variance ``var`` (n,) best (weighted least squares over
    ``DEPTH_GRID_M``, the minimum refined by a parabola in log depth); None when the best
    lies at the table's end or the scale is not positive. And the scale."""
    sound = model(group, None, t)
    if sound is None:
        return None, 0.0
    w = 1.0 / var
    rows: list[tuple[float, float, float]] = []  # (chi2, ln depth, scale)
    for d in DEPTH_GRID_M:
        gap = model(group, d, t)
        if gap is None:
            continue
        m = np.log(np.maximum(gap, 1e-300)) - np.log(np.maximum(sound, 1e-300))
        mw = m - (m * w).sum() / w.sum()
        cw = contrast - (contrast * w).sum() / w.sum()
        scale = max(float((mw * cw * w).sum() / max((mw * mw * w).sum(), 1e-300)), 0.0)
        rows.append((float(((cw - scale * mw) ** 2 * w).sum()), float(np.log(d)), scale))
    if len(rows) < 3:
        return None, 0.0
    chi, logd, scale = np.array(rows).T
    k = int(np.argmin(chi))
    if k in (0, len(rows) - 1) or not scale[k] > 0:
        return None, float(scale[k])
    x, y = logd[k - 1 : k + 2], chi[k - 1 : k + 2]
    a, b, _ = np.polyfit(x, y, 2)
    best = float(-b / (2 * a)) if a > 0 else float(logd[k])
    return float(np.exp(np.clip(best, x[0], x[-1]))), float(scale[k])


def _region_depth(
    rise: np.ndarray, t: np.ndarray, labels: np.ndarray, i: int, groups: np.ndarray,
    judged: np.ndarray, sigma_k: float, opts: DelaminationOptions, model: DepthModel | None,
    score: np.ndarray,
) -> tuple[float | None, float]:  # fmt: skip
    """Region ``i``'s depth from the log contrast of its core (``depth_core``) against the
    ring of sound pixels of its group around it (``ring_px`` beyond its edge, outside every
    region); see ``_fit_depth``."""
    m = labels == i
    g = int(np.bincount(groups[m]).argmax())
    inner, outer = (max(1, int(r)) for r in opts.ring_px)
    ring = ndimage.binary_dilation(m, iterations=outer) & ~ndimage.binary_dilation(
        m, iterations=inner
    )
    ring &= judged & (groups == g) & (labels == 0)
    if model is None or ring.sum() < opts.min_ring_pixels:
        return None, 0.0
    core = m & (score >= opts.depth_core * float(score[m].max()))
    y_in, v_in = _log_mean(rise, core, sigma_k)
    y_out, v_out = _log_mean(rise, ring, sigma_k)
    return _fit_depth(y_in - y_out, v_in + v_out, t, g, model)


def detect_delaminations(
    frames: np.ndarray,
    times_s: np.ndarray,
    cold_frames: int,
    groups: np.ndarray,
    *,
    options: DelaminationOptions | None = None,
    depth_model: DepthModel | None = None,
) -> DelaminationMap:
    """Delamination map of one record by the rule of the module docstring.

    Parameters
    ----------
    frames : ndarray, shape (n, h, w), K — the record, its first ``cold_frames`` before the
        heating.
    times_s : ndarray, shape (n,) — time since the heating start, s.
    groups : ndarray, shape (h, w), int — pixels of one laminate share a value >= 0; -1 is
        not judged (off the part).
    depth_model : the 1-D rise of a group's laminate with a gap at a depth (``DepthModel``);
        None: no depths.
    """
    opts = options or DelaminationOptions()
    f = np.asarray(frames, dtype=np.float64)
    t = np.asarray(times_s, dtype=np.float64)
    if cold_frames < 2 or f.shape[0] != t.size:
        raise AnalysisError("the delamination map needs >= 2 cold frames and a time per frame")
    rise = f - f[:cold_frames].mean(axis=0)
    on = np.asarray(groups) >= 0
    var_px = f[:cold_frames].var(axis=0, ddof=1)
    sigma = float(np.sqrt(np.mean(var_px[on]))) if on.any() else 0.0
    after = t > max(opts.earliest_s, 0.0)
    peak = ndimage.uniform_filter1d(rise[after], 5, axis=0).max(axis=0)
    judged = on & (peak >= opts.min_snr * max(sigma, 1e-12))
    if judged.sum() < opts.min_ring_pixels or sigma <= 0:
        empty = np.zeros(judged.shape, dtype=bool)
        return DelaminationMap(empty, np.zeros(judged.shape, np.int32), np.zeros(judged.shape),
                               judged, (), np.inf, sigma)  # fmt: skip
    ta = t[after]
    slopes, sigmas, starts = slope_images(rise[after], ta, sigma, opts)
    zs = [
        _pooled(
            _smoothed(_z_image(s, sg, groups, judged, opts)[0], judged, opts.smoothing_px), judged
        )
        for s, sg in zip(slopes, sigmas, strict=True)
    ]
    score = np.max(zs, axis=0)
    threshold = bonferroni_z(opts.false_alarm_rate, float(judged.sum()) * len(starts))
    labels = _regions(score, opts, threshold)
    regions = []
    for i in range(1, int(labels.max()) + 1):
        m = labels == i
        ys, xs = np.nonzero(m)
        depth, scale = _region_depth(rise[after], ta, labels, i, np.asarray(groups), judged,
                                     sigma, opts, depth_model, score)  # fmt: skip
        regions.append(DelaminationRegion(int(m.sum()), (float(xs.mean()), float(ys.mean())),
                                          float(score[m].max()), depth, scale))  # fmt: skip
    return DelaminationMap(labels > 0, labels, score, judged, tuple(regions), threshold, sigma)
