"""Defect detection against the sound area: ``defects.npy``, a score, depths.

Rule (thresholds from the noise or fixed a priori; none set by IoU on a scored file):

1. **Images.** By default the *log-log slope* d ln T / d ln t, the least-squares slope over
   every frame between t and 2 t (thermal.defect_slope), at up to 40 log-spaced t from 3
   pulse lengths after the heating start (earlier, the slope shows the pulse's own spatial
   pattern) over the cooling (the whole record for a step heated to the end). A subsurface
   defect that resists the heat flow holds the heat above it: its slope is *higher*, near
   t ~ d^2 / alpha for a defect at depth d, so defects at several depths peak in different
   images. The slope does not depend on the absorbed energy or the emissivity, which scale
   T. ``image="phase"`` scores the plain FFT phase at one bin instead (the peer's image; a
   defect's phase is *lower*).
2. Each image is smoothed by a Gaussian of ``smoothing_px`` (3 px: the FE mesh / detector
   pattern of a few px averages out, a defect of a few mm across does not).
3. The sound level is the median over ``reference`` when given; otherwise a least-trimmed-
   squares quadratic surface (thermal.defect_sound: fitted to the half of the pixels it fits
   best, so a defect of up to half the view cannot pull it), which also takes out the slow
   lateral trends of a finite ROI (edges, non-uniform heating).
4. ``score`` = (image - sound) / sigma (sign: towards the defect), sigma the robust spread
   of the sound pixels.
5. Regions: ``score > threshold`` (3), each cut at half its peak; a region is kept when it
   has ``min_pixels``, peaks inside the view (not in the border strip of 2 ``smoothing_px``,
   where the ROI's edge and the smoothing's padding show) and its peak reaches the z at which
   the record's images (counted as the disjoint octaves they span) expect 0.01 false regions
   on a sound view (thermal.defect_threshold: the Euler characteristic of a smooth Gaussian
   field of the residual's own smoothness; ~4.4-4.8 on 64-100 px views). A view with fewer
   than twice as many independent noise samples as the surface has terms is not judged.
6. **One region per defect, each at its own time:** the regions of all images, strongest
   peak first; one touching (within 2 ``smoothing_px``) a region already taken is its heat
   spreading sideways and is dropped. Each kept region is re-sized at half its peak on the
   least smoothed image (1, 2 px, then its own) whose half-peak stands 3 sigma above the
   sound level (the 3 px blur widens a small defect; under noise a finer edge is the noise's).

Depth: for each region, the blind frequency of its median phase contrast against the sound
phase, ``depth = C1 sqrt(alpha / (pi f_b))``, where the band resolves one, the contrast
reverses past it, and its 1-sigma is at most 20 % (:func:`with_depths`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from scipy import ndimage

from thermal.defect_depth import with_depths
from thermal.defect_slope import SLOPE_RATIO, log_slope_images
from thermal.defect_sound import sound_level
from thermal.defect_threshold import peak_threshold
from thermal.errors import AnalysisError
from thermal.ppt import PPTResult

__all__ = [
    "DefectMap",
    "DefectOptions",
    "DefectRegion",
    "detect_defects",
    "detect_defects_in_time",
    "log_slope_images",
    "with_depths",
]

Box = tuple[int, int, int, int]


@dataclass(frozen=True)
class DefectOptions:
    """Parameters of the rule in the module docstring."""

    bin_index: int = 1
    smoothing_px: float = 3.0
    threshold: float = 3.0
    # None: from the noise (thermal.defect_threshold); a number: that z.
    peak_threshold: float | None = None
    min_pixels: int = 5
    # Quadratic: a plane misses the bowl of a finite ROI's edges; the LTS fit
    # (thermal.defect_sound) keeps it from following a defect of up to half the view.
    surface_order: int = 2


@dataclass(frozen=True)
class DefectRegion:
    """One connected defect: its size, centroid (x, y) in px and depth (m) where resolved."""

    pixels: int
    centroid_px: tuple[float, float]
    depth_m: float | None
    depth_sigma_m: float | None = None


@dataclass(frozen=True)
class DefectMap:
    """Output of :func:`detect_defects` / :func:`detect_defects_in_time`.

    Attributes
    ----------
    defects : ndarray, shape (h, w), bool
    score : ndarray, shape (h, w), float32 — robust z against the sound area (towards defect)
    regions : tuple of DefectRegion
    labels : ndarray, shape (h, w), int32 — 0 sound, i + 1 in ``regions[i]``
    image : "log_slope" or "phase" — what was scored
    bin_freq_hz : float — frequency of the phase image (NaN for the contrast image)
    time_s : float — start time of the slope image (NaN for the phase), s
    """

    defects: np.ndarray
    score: np.ndarray
    regions: tuple[DefectRegion, ...]
    labels: np.ndarray
    image: Literal["log_slope", "phase"] = "phase"
    bin_freq_hz: float = float("nan")
    time_s: float = float("nan")


# Fewer pixels with signal than this give no sound level (the quadratic surface has 6 terms).
_MIN_SCORED_PIXELS = 10


@dataclass(frozen=True)
class _Scored:
    """A scored image: z (h, w) towards a defect, and the pixels its sound level rests on."""

    z: np.ndarray
    sound: np.ndarray
    fitted: int | None = None  # terms of the sound level (None: a reference box's median)


def _score(
    image: np.ndarray,
    reference: Box | None,
    opts: DefectOptions,
    valid: np.ndarray | None = None,
) -> _Scored:
    """Robust z of ``image`` (h, w; larger = towards a defect) against the sound level; 0
    outside ``valid`` (h, w) bool (pixels without signal neither score nor set the level)."""
    ok = np.ones(image.shape, dtype=bool) if valid is None else valid
    if ok.sum() < _MIN_SCORED_PIXELS:  # nothing to judge a sound level on: no defect
        return _Scored(np.zeros(image.shape), np.zeros(image.shape, dtype=bool))
    # Pixels without signal take the median of the rest before smoothing: their noise must
    # not bleed into their neighbours' score.
    filled = np.where(ok, image, np.median(image[ok]) if ok.any() else 0.0)
    smooth = ndimage.gaussian_filter(filled.astype(np.float64), opts.smoothing_px, mode="nearest")
    if reference is not None:
        x0, y0, x1, y1 = reference
        box = np.zeros(image.shape, dtype=bool)
        box[y0:y1, x0:x1] = True
        sound = box & ok if (box & ok).any() else box
        excess = smooth - float(np.median(smooth[sound]))
        spread = excess[sound]
        sigma = 1.4826 * float(np.median(np.abs(spread - np.median(spread)))) + 1e-12
    else:
        level = sound_level(smooth, opts.surface_order, valid=ok)
        excess, sound, sigma = smooth - level.surface, level.sound, level.sigma + 1e-12
        terms = (opts.surface_order + 1) * (opts.surface_order + 2) // 2
        return _Scored(np.asarray(np.where(ok, excess / sigma, 0.0)), sound, terms)
    return _Scored(np.asarray(np.where(ok, excess / sigma, 0.0)), sound)


def _inner(shape: tuple[int, int], opts: DefectOptions) -> np.ndarray:
    """The view without its border strip of 2 ``smoothing_px``: a region that never leaves
    the strip is the ROI's lateral boundary or the smoothing's edge handling (whose pixels
    also carry more noise: fewer neighbours average there)."""
    inner = np.zeros(shape, dtype=bool)
    m = min(max(1, int(np.ceil(2 * opts.smoothing_px))), min(shape) // 4)
    inner[m:-m, m:-m] = True
    return inner


def _threshold(
    scored: _Scored, opts: DefectOptions, images: float, valid: np.ndarray | None
) -> float:
    """The peak a region needs: the user's, or the noise's false-alarm rate over the view
    (thermal.defect_threshold), the noise's smoothness measured on the sound pixels."""
    if opts.peak_threshold is not None:
        return opts.peak_threshold
    inner = _inner(scored.z.shape, opts)
    view = inner if valid is None else inner & valid
    # The noise's smoothness on the sound pixels inside the view; a user's box may lie in the
    # border strip (an edge strip of the part): then on the box itself.
    judged = (
        inner & scored.sound if (inner & scored.sound).sum() >= _MIN_SCORED_PIXELS else scored.sound
    )
    if judged.sum() < _MIN_SCORED_PIXELS:
        return np.inf
    # A user's reference box is the sound area by decree: its median is not judged.
    terms = 0 if scored.fitted is None else scored.fitted
    limit = peak_threshold(
        scored.z,
        judged,
        images,
        fitted=terms,
        level_px=float(scored.sound.sum()),
        area_px=float(view.sum()),
    )
    return max(opts.threshold, limit)


def _labels(score: np.ndarray, opts: DefectOptions, peak_min: float) -> np.ndarray:
    """Region labels (h, w) int32 by step 5 of the rule."""
    labels, n = ndimage.label(score > opts.threshold)
    if not n:
        return np.zeros(score.shape, dtype=np.int32)
    # Each region ends at half its peak contrast (the usual half-maximum sizing): with a
    # strong defect the smoothed halo stays above the threshold far past the edge.
    peaks = np.asarray(ndimage.maximum(score, labels, index=np.arange(1, n + 1)))
    half = np.concatenate([[np.inf], 0.5 * peaks])[labels]
    labels, n = ndimage.label((labels > 0) & (score >= half))
    index = np.arange(1, n + 1)
    sizes = np.asarray(ndimage.sum(np.ones_like(score), labels, index=index))
    # A region must peak inside the view, not in its border strip (_inner): an effect that
    # peaks on the border comes from beyond it (the ROI's edge, the smoothing's padding).
    inner = _inner(score.shape, opts)
    peaks = np.asarray(ndimage.maximum(score, labels, index=index))
    where = ndimage.maximum_position(score, labels, index=index)
    inside = np.array([bool(inner[p]) for p in where], dtype=bool)
    keep = index[(sizes >= opts.min_pixels) & (peaks >= peak_min) & inside]
    kept = np.zeros(score.shape, dtype=np.int32)
    for i, lab in enumerate(keep):
        kept[labels == lab] = i + 1
    return kept


def _sized(
    labels: np.ndarray,
    image: np.ndarray,
    reference: Box | None,
    opts: DefectOptions,
    valid: np.ndarray | None = None,
) -> np.ndarray:
    """Each region (labels (h, w) int32) re-cut at half its peak on the least smoothed image
    (1, 2 px, then the detection's own) on which that half-peak stands ``threshold`` sigma
    above the sound level: the detection's blur widens a small defect by its own width, but
    under noise a finer image's edge is the noise's, not the defect's."""
    scales = [s for s in (1.0, 2.0) if s < opts.smoothing_px]
    finer = [_score(image, reference, replace(opts, smoothing_px=s), valid) for s in scales]
    out = np.zeros(labels.shape, dtype=np.int32)
    for i in range(1, int(labels.max()) + 1):
        region = labels == i
        near = ndimage.binary_dilation(region, iterations=3)
        cut = region
        for fine in finer:
            z = fine.z
            if 0.5 * z[near].max() >= opts.threshold:
                cut, _ = ndimage.label(near & (z >= 0.5 * z[near].max()))
                hit = np.unique(cut[region & (cut > 0)])
                cut = np.isin(cut, hit[hit > 0])
                break
        out[cut & (out == 0)] = i
    return out


def region_of(mask: np.ndarray) -> DefectRegion:
    """The region of the pixels set in ``mask`` (h, w) bool: its size and centroid (x, y) px."""
    ys, xs = np.nonzero(mask)
    return DefectRegion(int(xs.size), (float(xs.mean()), float(ys.mean())), None)


def _regions(labels: np.ndarray) -> tuple[DefectRegion, ...]:
    return tuple(region_of(labels == i + 1) for i in range(int(labels.max())))


def detect_defects(
    result: PPTResult,
    *,
    reference: Box | None = None,
    options: DefectOptions | None = None,
    diffusivity_m2s: float | None = None,
    c1: float = 1.82,
    valid: np.ndarray | None = None,
) -> DefectMap:
    """Defect map of a PPT result's phase image (``image="phase"`` of the module docstring).

    Parameters
    ----------
    result : PPTResult
        Phase (n_freq, h, w) rad of the analysis window.
    reference : (x0, y0, x1, y1), optional
        Sound area in pixels (exclusive ends); default: estimated (robust surface).
    diffusivity_m2s, c1 : optional
        For the depth of each region (None: no depth).
    valid : ndarray, shape (h, w), bool, optional
        Pixels with signal (thermal.adequacy.signal_to_noise); the others are never defects.
    """
    opts = options or DefectOptions()
    if not 1 <= opts.bin_index < result.freqs_hz.size:
        raise AnalysisError(
            f"defect bin {opts.bin_index} is outside the PPT's 1..{result.freqs_hz.size - 1}"
        )
    image = -result.phase[opts.bin_index]
    scored = _score(image, reference, opts, valid)
    labels = _labels(scored.z, opts, _threshold(scored, opts, 1.0, valid))
    labels = _sized(labels, image, reference, opts, valid)
    found = DefectMap(
        defects=labels > 0,
        score=scored.z.astype(np.float32),
        regions=_regions(labels),
        labels=labels,
        image="phase",
        bin_freq_hz=float(result.freqs_hz[opts.bin_index]),
    )
    if diffusivity_m2s is None:
        return found
    return with_depths(found, result, reference, diffusivity_m2s, c1)


def detect_defects_in_time(
    frames: np.ndarray,
    times_s: np.ndarray,
    *,
    reference: Box | None = None,
    options: DefectOptions | None = None,
    valid: np.ndarray | None = None,
    earliest_s: float = 0.0,
) -> DefectMap:
    """Defect map from the log-log slope (``image="log_slope"`` of the module docstring).

    Parameters
    ----------
    frames : ndarray, shape (n, h, w)
        Rise above the cold frames, K (the cooling; the whole record for a step to the end).
    times_s : ndarray, shape (n,)
        Their times since the heating start, s (> 0).
    reference : (x0, y0, x1, y1), optional
        Sound area in pixels (exclusive ends); default: estimated (robust surface).
    valid : ndarray, shape (h, w), bool, optional
        Pixels with signal (thermal.adequacy.signal_to_noise); the others are never defects.
    earliest_s : float
        First start time of a slope image, s (the caller's: a few pulse lengths, before which
        the slope shows the heating's own spatial pattern).
    """
    opts = options or DefectOptions()
    images, times = log_slope_images(frames, times_s)
    if times[-1] > earliest_s:
        later = times >= earliest_s
        images, times = images[later], times[later]
    # The images span this many disjoint octaves (adjacent ones overlap): the number of
    # independent looks the false-alarm rate is shared among.
    looks = 1.0 + float(np.log(times[-1] / times[0]) / np.log(SLOPE_RATIO))
    found: list[tuple[float, int, np.ndarray]] = []  # (peak z, image, region)
    scores = []
    for k, image in enumerate(images):
        scored = _score(image, reference, opts, valid)
        scores.append(scored.z.astype(np.float32))
        labels = _labels(scored.z, opts, _threshold(scored, opts, looks, valid))
        for i in range(1, int(labels.max()) + 1):
            region = labels == i
            found.append((float(scored.z[region].max()), k, region))
    # Each defect at its own time of maximum contrast: the strongest region first, then every
    # region of another image that does not overlap one already taken (a deeper defect
    # peaks later, a shallow one earlier).
    out = np.zeros(images.shape[1:], dtype=np.int32)
    first_k = -1
    halo = max(1, int(np.ceil(2 * opts.smoothing_px)))
    for _, k, region in sorted(found, key=lambda f: -f[0]):
        # A weaker region touching a stronger one's halo is that defect's heat spreading
        # sideways (the flanks that light up as its contrast reverses), not a second defect.
        if (out[ndimage.binary_dilation(region, iterations=halo)] > 0).any():
            continue
        sized = _sized(region.astype(np.int32), images[k], reference, opts, valid) > 0
        out[sized & (out == 0)] = int(out.max()) + 1
        first_k = k if first_k < 0 else first_k
    return DefectMap(
        defects=out > 0,
        # The score shown is the strongest region's image (a maximum over all the images
        # would lift every sound pixel's score by the many looks).
        score=scores[first_k] if first_k >= 0 else np.max(scores, axis=0),
        regions=_regions(out),
        labels=out,
        image="log_slope",
        time_s=float(times[first_k]) if first_k >= 0 else float("nan"),
    )
