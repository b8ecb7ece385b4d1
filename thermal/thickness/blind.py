"""Blind-frequency thickness: where the phase contrast against a reference first vanishes.

The phase contrast of a pixel against a reference (a sound area, or the model's semi-infinite
phase) first vanishes at the blind frequency ``f_b``; ``z = C1 * sqrt(alpha / (pi * f_b))``.

Window from the pulse start: sample and reference are linear responses to the same flux
q(t), so over [0, inf) their transforms are Q(f) H_L(f) and Q(f) H_inf(f) and the contrast is
arg(H_L / H_inf) = arg coth((1 + i) L / mu) = -atan(sin(2x) / sinh(2x)), x = L / mu, for the
adiabatic slab: whatever the pulse, it vanishes first at x = pi / 2, i.e.
f_b = pi alpha / (4 L^2), C1 = pi / 2 (the default for this window; ``extension="hold"``
makes the record's transform approach the one over [0, inf)). The classic cooling window
keeps the literature's 1.82. Where Q(f) = 0 (f = k / pulse_s for a square or lagged pulse)
both spectra are truncation noise: :func:`pulse_notch_mask` takes those bins out.

:func:`calibrate_c1` fits C1 on the model, but only over :func:`resolvable_thicknesses`: a
wall whose blind frequency lies below the record's own resolution (or whose diffusion time
exceeds the window) has no crossing to calibrate on, and fitting it biased C1 by +75 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from thermal.errors import AnalysisError
from thermal.ppt import PPTOptions, PPTResult
from thermal.thickness.flags import Reason, ThicknessLimits, ThicknessMap, limit_flags
from thermal.thickness.forward import (
    Forward,
    model_phase,
    ppt_freqs,
    reference_phase,
    wrap_phase,
)

__all__ = [
    "C1Curve",
    "blind_frequency",
    "blind_frequency_thickness",
    "calibrate_c1",
    "model_c1_curve",
    "phase_noise",
    "pulse_notch_mask",
    "resolvable_thicknesses",
]

_REFINE_ITERATIONS = 4


def phase_noise(phase: np.ndarray) -> np.ndarray:
    """Per-bin phase noise (n_freq,) in rad from neighbouring-pixel differences.

    Thickness varies slowly across the image, so the difference of horizontal neighbours is
    noise; its median absolute value / (0.6745 sqrt 2) is a robust sigma.

    Parameters
    ----------
    phase : ndarray, shape (n_freq, h, w), rad
    """
    if phase.shape[2] >= 2:
        d = np.diff(phase, axis=2)
    elif phase.shape[1] >= 2:
        d = np.diff(phase, axis=1)
    else:
        return np.zeros(phase.shape[0])
    if d.dtype.kind != "f":
        d = d.astype(np.float64)
    # |angle(exp(i d))| without the complex round trip (the same to float round-off, in d's
    # dtype, several times faster): |d| modulo 2 pi, folded onto [0, pi]
    two_pi = np.asarray(2.0 * np.pi, dtype=d.dtype)
    a = np.abs(d.reshape(phase.shape[0], -1), out=d.reshape(phase.shape[0], -1))
    if a.size and float(a.max()) >= two_pi:  # PPT phases lie in [-pi, pi]: never here
        a = np.mod(a, two_pi)
    a = np.minimum(a, two_pi - a, out=a)
    return np.asarray(np.median(a, axis=1) / (0.6745 * np.sqrt(2.0)))


def pulse_notch_mask(freqs_hz: np.ndarray, pulse_s: float, min_gain: float = 0.2) -> np.ndarray:
    """Bins (n_freq,) bool, True where the pulse spectrum is not near one of its zeros.

    A pulse of length ``pulse_s`` (square, or through a first-order lag) has spectral zeros at
    ``f = k / pulse_s``; there the phase of a window that holds the heating is truncation noise.
    A bin is kept when ``f pulse_s < 1/2`` or ``|sin(pi f pulse_s)| >= min_gain`` (0.2 drops ~13 % of the band, the
    bins whose signal is below a fifth of the pulse envelope).

    Parameters
    ----------
    freqs_hz : ndarray, shape (n_freq,), Hz
    pulse_s : float
        Pulse (trigger) length, s; <= 0 keeps every bin.
    """
    f = np.asarray(freqs_hz, dtype=np.float64)
    if not pulse_s > 0:
        return np.ones(f.shape, dtype=bool)
    # Below the first zero (f pulse < 1/2) the pulse spectrum is near its DC value: keep.
    return np.asarray((np.abs(np.sin(np.pi * f * pulse_s)) >= min_gain) | (f * pulse_s < 0.5))


def blind_frequency(
    contrast: np.ndarray,
    freqs_hz: np.ndarray,
    threshold_rad: float = 0.0,
    n_valid: int | None = None,
    valid_bins: np.ndarray | None = None,
    floor_rad: float | np.ndarray = 0.0,
    refine_fraction: float = 0.0,
    refine_iterations: int = _REFINE_ITERATIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """End of the first contrast lobe: where it first decays to ``threshold_rad``.

    Parameters
    ----------
    contrast : ndarray, shape (n_freq, m), rad — phase minus reference phase; bin 0 ignored
    freqs_hz : ndarray, shape (n_freq,)
    n_valid : int, optional
        Only bins ``1 .. n_valid - 1`` are searched (the band where the phase is not noise).
    valid_bins : ndarray (n_freq,) bool, optional
        Bins to search (e.g. :func:`pulse_notch_mask`); the others are skipped and the crossing
        is interpolated between the kept neighbours.
    floor_rad : float or ndarray (n_freq,)
        The lobe starts at the first bin whose contrast exceeds this (e.g. a few times the
        phase noise): the lowest lobe is the wall's; a larger lobe far above it is model
        mismatch at high frequencies (pulse shape, lag), not a thinner wall.
    refine_fraction : float
        > 0: the crossing is refined by a line fitted over ``f_b (1 -+ refine_fraction)``
        (:func:`_refined_crossing`); 0 keeps the first crossing.
    refine_iterations : int
        Refinements, each centred on the last one's zero: one window centred on a crossing
        that noise brought early cannot reach the lobe's end (+15 % on a 0.8 mm wall at
        10 Hz / 150 s / 50 mK); four converge (the noise-free value within 1 %).

    Returns
    -------
    f_b : (m,) Hz, linearly interpolated — +inf when the lobe does not end inside the band
        (crack / very thin), 0 when there is no lobe (thicker than the band resolves)
    step : (m,) — contrast change across the crossing (rad), for the confidence
    """
    stop = contrast.shape[0] if n_valid is None else max(min(n_valid, contrast.shape[0]), 2)
    keep = np.ones(stop - 1, dtype=bool)
    if valid_bins is not None:
        keep = np.asarray(valid_bins, dtype=bool)[1:stop]
    c = contrast[1:stop][keep].astype(np.float64)
    f = freqs_hz[1:stop][keep]
    if f.size < 2:
        raise AnalysisError("blind_frequency: fewer than 2 usable bins in the band")
    m = np.arange(c.shape[1])
    floor = np.broadcast_to(np.asarray(floor_rad, dtype=np.float64), contrast.shape[:1])
    above = np.abs(c) > floor[1:stop][keep][:, None]
    first = np.argmax(above, axis=0)
    sign = np.where(c[first, m] < 0, -1.0, 1.0)
    level = sign * c - threshold_rad  # positive while the contrast persists
    below = (level <= 0) & (np.arange(c.shape[0])[:, None] > first)
    k = np.where(above.any(axis=0), np.argmax(below, axis=0), 0)
    never = ~below.any(axis=0) & above.any(axis=0)
    km = np.maximum(k - 1, 0)
    l0, l1 = level[km, m], level[k, m]
    frac = np.where(l0 - l1 > 0, l0 / np.where(l0 - l1 > 0, l0 - l1, 1.0), 0.0)
    fb = np.where(k == 0, 0.0, f[km] + np.clip(frac, 0.0, 1.0) * (f[k] - f[km]))
    for _ in range(refine_iterations if refine_fraction > 0 else 0):
        fb = _refined_crossing(level, f, fb, refine_fraction)
    fb = np.where(never, np.inf, fb)
    return fb, np.abs(l0 - l1)


def _refined_crossing(
    level: np.ndarray, f: np.ndarray, fb: np.ndarray, fraction: float
) -> np.ndarray:
    """Zero of a straight line fitted to ``level`` over ``fb (1 -+ fraction)`` per column.

    The first crossing of a noisy contrast comes early (noise crosses first), which biased
    thin walls by +16 % at 50 mK; the 1-D contrast is close to linear in f over +-30 % of
    f_b, so a line through all those bins averages the noise out.
    """
    out = fb.copy()
    ok = np.isfinite(fb) & (fb > 0)
    lo, hi = fb * (1.0 - fraction), fb * (1.0 + fraction)
    inside = (f[:, None] >= lo[None]) & (f[:, None] <= hi[None]) & ok[None]
    n = inside.sum(axis=0)
    x = np.where(inside, f[:, None] - fb[None], 0.0)
    y = np.where(inside, level, 0.0)
    sx, sy = x.sum(axis=0), y.sum(axis=0)
    sxx, sxy = (x * x).sum(axis=0), (x * y).sum(axis=0)
    den = n * sxx - sx * sx
    slope = np.where(den > 0, (n * sxy - sx * sy) / np.where(den > 0, den, 1.0), 0.0)
    icpt = np.where(n > 0, (sy - slope * sx) / np.maximum(n, 1), 0.0)
    # A decaying lobe (slope < 0) with >= 4 bins: its zero, kept inside the window.
    good = ok & (n >= 4) & (slope < 0)
    shift = np.where(good, -icpt / np.where(slope < 0, slope, -1.0), 0.0)
    out[good] = np.clip(fb + shift, lo, hi)[good]
    return out


def _c1_thickness(fb: np.ndarray, diffusivity: float, c1: float | np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(c1 * np.sqrt(diffusivity / (np.pi * fb)))


@dataclass(frozen=True)
class C1Curve:
    """C1 as a function of the blind frequency, measured on the model (:func:`model_c1_curve`).

    ``log_fb`` (m,) increasing, ``c1`` (m,): between two model walls C1 is interpolated in
    log f_b, beyond the ends held at the end value.
    """

    log_fb: np.ndarray
    c1: np.ndarray

    def __call__(self, fb: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.log(np.where(np.isfinite(fb) & (fb > 0), fb, 1.0))
        return np.asarray(np.interp(x, self.log_fb, self.c1))


def model_c1_curve(
    forward: Forward,
    thicknesses_m: np.ndarray,
    diffusivity_m2s: float,
    times_s: np.ndarray,
    dt_s: float,
    reference_phase_rad: np.ndarray,
    options: PPTOptions | None = None,
    valid_bins: np.ndarray | None = None,
    refine_fraction: float = 0.3,
) -> C1Curve:
    """The blind rule run on the model's own walls, noise-free, with the record's sampling,
    window and extension: C1 = z / sqrt(alpha / (pi f_b)) per wall.

    ``pi / 2`` is exact for a continuous record over [0, inf); a sampled, finite one moves the
    crossing (the aliased spectrum adds to both phases; the record ends): 10 Hz / 150 s read
    a 0.8 mm wall 14 % thin and 4.5 mm 4 % thin with pi / 2. Measured per wall, the
    conversion carries none of that bias; the crossing itself is still the data's.
    """
    opts = options or PPTOptions()
    fbs, c1s = [], []
    for thickness in np.atleast_1d(thicknesses_m):
        phase = model_phase(forward, float(thickness), times_s, dt_s, opts)
        freqs = ppt_freqs(len(times_s), dt_s, opts, phase.size)
        contrast = wrap_phase(phase - reference_phase_rad)[:, None]
        fb, _ = blind_frequency(
            contrast, freqs, valid_bins=valid_bins, refine_fraction=refine_fraction
        )
        if np.isfinite(fb[0]) and fb[0] > 0:
            fbs.append(float(fb[0]))
            c1s.append(float(thickness / np.sqrt(diffusivity_m2s / (np.pi * fb[0]))))
    if len(fbs) < 2:
        raise AnalysisError("model_c1_curve: the model resolves fewer than 2 of the walls")
    order = np.argsort(fbs)
    log_fb, idx = np.unique(np.log(np.asarray(fbs)[order]), return_index=True)
    return C1Curve(log_fb, np.asarray(c1s)[order][idx])


def _reference(
    result: PPTResult,
    reference: tuple[int, int, int, int] | None,
    reference_phase_rad: np.ndarray | None,
) -> np.ndarray:
    """The reference phase (n_freq,) rad: given, or the median of the sound box."""
    if reference_phase_rad is None:
        if reference is None:
            raise AnalysisError("give reference (a sound area box) or reference_phase_rad")
        reference_phase_rad = reference_phase(result, reference)
    ref = np.asarray(reference_phase_rad, dtype=np.float64)
    if ref.shape != (result.freqs_hz.size,):
        raise AnalysisError(
            f"reference_phase_rad must have shape ({result.freqs_hz.size},); got {ref.shape}"
        )
    return ref


def _band(
    result: PPTResult, valid_bins: np.ndarray | None, max_noise_rad: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Bins used (n_freq,) bool, their phase noise (n_freq,) rad, and the search's end bin."""
    n_freq = result.freqs_hz.size
    keep = np.ones(n_freq, dtype=bool) if valid_bins is None else np.asarray(valid_bins, bool)
    if keep.shape != (n_freq,):
        raise AnalysisError(f"valid_bins must have shape ({n_freq},); got {keep.shape}")
    noise = np.where(keep, phase_noise(result.phase), 0.0)  # skipped bins never end the band
    quiet = int(np.argmin(noise[1:])) + 1  # the lowest bins can be noisier than the middle
    noisy = np.flatnonzero(noise[quiet:] > max_noise_rad)
    return keep, noise, int(noisy[0] + quiet) if noisy.size else n_freq


def blind_frequency_thickness(
    result: PPTResult,
    diffusivity_m2s: float,
    *,
    reference: tuple[int, int, int, int] | None = None,
    reference_phase_rad: np.ndarray | None = None,
    c1: float = 1.82,
    threshold_rad: float = 0.0,
    max_noise_rad: float = 0.03,
    min_snr: float = 5.0,
    limits: ThicknessLimits | None = None,
    valid_bins: np.ndarray | None = None,
    refine_fraction: float = 0.3,
    c1_curve: C1Curve | None = None,
) -> ThicknessMap:
    """Thickness map by the blind-frequency method.

    Parameters
    ----------
    result : PPTResult
    diffusivity_m2s : float
        Through-thickness diffusivity alpha, m^2/s.
    reference : (x0, y0, x1, y1), optional
        Sound area in pixels; its median phase is the reference.
    reference_phase_rad : ndarray (n_freq,), optional
        Reference phase instead (e.g. :func:`semi_infinite_phase`, reference-free).
    c1 : float
        z = c1 * sqrt(alpha / (pi f_b)).
    threshold_rad : float
        Contrast level taken as vanished (0 = first zero crossing).
    max_noise_rad : float
        The search stops at the first bin whose phase noise (:func:`phase_noise`) exceeds
        this: beyond it a crossing is as likely noise as signal.
    min_snr : float
        Pixels whose largest contrast is below ``min_snr`` times that bin's phase noise (5: the
        largest of a few hundred noise bins rarely exceeds 4 sigma) have
        no lobe to end: flagged UNRESOLVED (as thick as the reference), not given a thickness.
    valid_bins : ndarray (n_freq,) bool, optional
        Bins used at all (e.g. :func:`pulse_notch_mask` for a window holding the heating);
        the others neither end the band nor count for the lobe.
    c1_curve : C1Curve, optional
        C1 per blind frequency measured on the model (:func:`model_c1_curve`), instead of
        the constant ``c1``.
    """
    if not diffusivity_m2s > 0 or not c1 > 0:
        raise AnalysisError(f"diffusivity_m2s and c1 must be > 0; got {diffusivity_m2s}, {c1}")
    lim = limits or ThicknessLimits()
    ref = _reference(result, reference, reference_phase_rad)
    n_freq, h, w = result.phase.shape
    contrast = wrap_phase(result.phase.reshape(n_freq, -1) - ref[:, None])
    keep, noise, n_valid = _band(result, valid_bins, max_noise_rad)
    fb, step = blind_frequency(
        contrast,
        result.freqs_hz,
        threshold_rad,
        n_valid,
        keep,
        floor_rad=min_snr * noise,
        refine_fraction=refine_fraction,
    )
    c1_used = c1_curve(fb) if c1_curve is not None else c1
    z = _c1_thickness(fb, diffusivity_m2s, c1_used)
    sigma = float(np.median(noise[1:n_valid][keep[1:n_valid]])) + 1e-12
    confidence = (step / sigma) ** 2 / (1.0 + (step / sigma) ** 2)
    band = np.flatnonzero(keep[1:n_valid]) + 1
    lobe = (np.abs(contrast[band]) / (noise[band, None] + 1e-12)).max(axis=0)
    flags, reasons = _blind_flags(z, fb, lobe, min_snr, lim)
    bad = reasons >= Reason.NO_CONTRAST
    z = np.where(bad, np.nan, z)
    confidence = np.where(bad, 0.0, confidence)
    if c1_curve is not None:
        good = np.isfinite(z)
        c1 = float(np.median(np.asarray(c1_used)[good])) if good.any() else float(c1_curve.c1[0])
    params: dict[str, Any] = {"c1": c1, "diffusivity_m2s": diffusivity_m2s}
    params["c1_from_model"] = c1_curve is not None
    params["threshold_rad"] = threshold_rad
    params["max_freq_searched_hz"] = float(result.freqs_hz[n_valid - 1])
    params["reference"] = list(reference) if reference is not None else "model"
    return ThicknessMap(
        thickness_m=z.reshape(h, w),
        confidence=confidence.reshape(h, w),
        flags=flags.reshape(h, w),
        reasons=reasons.reshape(h, w),
        method="blind",
        blind_freq_hz=fb.reshape(h, w),
        params=params,
    )


def _blind_flags(
    z: np.ndarray, fb: np.ndarray, lobe: np.ndarray, min_snr: float, limits: ThicknessLimits
) -> tuple[np.ndarray, np.ndarray]:
    """Flags and reasons of the blind method (see :mod:`thermal.thickness.flags`)."""
    reasons = np.zeros(z.shape, dtype=np.uint8)
    # A lobe that outlasts the band only bounds z from above: thinner than the record resolves.
    reasons[~np.isfinite(fb)] = Reason.THINNER_THAN_BAND
    # No lobe above the noise: as thick as the reference (or thicker than the band resolves).
    reasons[(fb == 0.0) | (lobe < min_snr)] = Reason.NO_CONTRAST
    return limit_flags(z, limits, reasons)


def resolvable_thicknesses(
    diffusivity_m2s: float, window_s: float, dt_s: float, pulse_s: float = 0.0, n: int = 8
) -> np.ndarray:
    """Thicknesses (n,) m whose blind crossing this record can place, log-spaced.

    From the one whose blind frequency ``pi alpha / (4 L^2)`` sits at a tenth of the Nyquist
    frequency (finer bins are noise-limited) or below the pulse spectrum's first zero
    ``1 / (2 pulse_s)`` (above it the crossing falls among the notches), to the one whose
    diffusion time ``L^2 / alpha`` is half the window (the contrast lobe must end inside the
    record's resolution 1 / T).
    """
    f_hi = 0.1 / (2.0 * dt_s)
    if pulse_s > 0:
        f_hi = min(f_hi, 0.5 / pulse_s)
    z_lo = np.sqrt(np.pi * diffusivity_m2s / (4.0 * f_hi))
    z_hi = np.sqrt(0.5 * window_s * diffusivity_m2s)
    if not z_hi > z_lo:
        raise AnalysisError(
            f"the window ({window_s:.3g} s at dt {dt_s:.3g} s) resolves no wall thickness for "
            f"diffusivity {diffusivity_m2s:.3g} m^2/s: calibrate_c1 has nothing to fit"
        )
    return np.geomspace(z_lo, z_hi, n)


def calibrate_c1(
    forward: Forward,
    thicknesses_m: np.ndarray,
    diffusivity_m2s: float,
    times_s: np.ndarray,
    dt_s: float,
    reference_phase_rad: np.ndarray,
    options: PPTOptions | None = None,
    threshold_rad: float = 0.0,
    valid_bins: np.ndarray | None = None,
) -> float:
    """C1 that makes the blind method exact on the model (median over ``thicknesses_m``).

    ``valid_bins`` (n_freq,) bool: bins searched, as in :func:`blind_frequency_thickness`.
    """
    opts = options or PPTOptions()
    c1s = []
    for thickness in np.atleast_1d(thicknesses_m):
        phase = model_phase(forward, float(thickness), times_s, dt_s, opts)
        freqs = ppt_freqs(len(times_s), dt_s, opts, phase.size)
        contrast = wrap_phase(phase - reference_phase_rad)[:, None]
        fb, _ = blind_frequency(contrast, freqs, threshold_rad, valid_bins=valid_bins)
        if np.isfinite(fb[0]) and fb[0] > 0:
            c1s.append(thickness / np.sqrt(diffusivity_m2s / (np.pi * fb[0])))
    if not c1s:
        raise AnalysisError("calibrate_c1: no blind frequency resolved for any thickness")
    return float(np.median(c1s))
