"""Steps of :func:`thermal.analysis.analyse` on whole maps: the blind thickness map, walls
beyond the record, depths of defects from the thickness map, the flags merged, the display bin."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from api_schemas.analysis import (
    AnalysisOptionsModel,
)
from thermal.adequacy import Adequacy
from thermal.defects import (
    DefectMap,
)
from thermal.heating import Heating
from thermal.lateral import MAX_LATERAL_SHARE
from thermal.ppt import PPTOptions, PPTResult
from thermal.preprocess import CoolingSequence
from thermal.thickness import (
    DEFECT,
    UNRESOLVED,
    Forward,
    Reason,
    ThicknessLimits,
    ThicknessMap,
    blind_frequency_thickness,
    calibrate_c1,
    model_c1_curve,
    model_phase,
    phase_noise,
    pulse_notch_mask,
    resolvable_thicknesses,
)

__all__ = [
    "beyond_window",
    "blind_thickness_map",
    "depths_from_thickness",
    "display_bin",
    "merge_flags",
]

# A plate this thick is semi-infinite for any record shorter than an hour (L^2/alpha ~ 6000 s).
_SEMI_INFINITE_M = 50e-3
# A wall is resolved when its diffusion time is at most this many record lengths.
MAX_WINDOWS = 4.0
# An "ok" wall's 1-sigma may be at most this share of it: beyond, the noise and the
# neighbourhood's residual allow the number to be off by the 10 % the held-out checks call
# wrong at one sigma. (5 % would refuse half the centre of the Plexiglas 3 mm hole, whose
# sigma is 2-6 %; the sound 5 mm plate's "ok" pixels, read 2.4-4.5 mm, have 12-84 %.)
MAX_REL_SIGMA = 0.10
# Model walls of the blind method's C1 curve (log-spaced over the table's range).
_C1_CURVE_WALLS = 40


def blind_thickness_map(
    seq: CoolingSequence,
    res: PPTResult,
    forward: Forward,
    alpha: float,
    c1: float,
    ppt_opts: PPTOptions,
    heating: Heating,
    opts: AnalysisOptionsModel,
) -> tuple[ThicknessMap, float]:
    """Blind-frequency map and the C1 used: given (--c1), calibrated over resolvable walls
    (--calibrate-c1), or by default, against the model's semi-infinite phase, measured on the
    model per blind frequency (thermal.thickness.model_c1_curve; the median reported)."""
    # A window holding the heating: skip the bins at the zeros of the pulse spectrum.
    holds_heating = seq.pulse.end_index > seq.pulse.start_index and seq.times_s[0] < heating.pulse_s
    valid = pulse_notch_mask(res.freqs_hz, heating.pulse_s) if holds_heating else None
    ref = None
    if opts.reference is None or opts.calibrate_c1:
        ref = model_phase(forward, _SEMI_INFINITE_M, seq.times_s, seq.dt_s, ppt_opts)
    if opts.calibrate_c1:
        assert ref is not None
        span = float(seq.times_s[-1] - seq.times_s[0])
        walls = resolvable_thicknesses(alpha, span, seq.dt_s, heating.pulse_s)
        c1 = calibrate_c1(
            forward, walls, alpha, seq.times_s, seq.dt_s, ref, ppt_opts, valid_bins=valid
        )
    curve = None
    if ref is not None and opts.c1 is None and not opts.calibrate_c1:
        walls = np.geomspace(opts.grid_min_m, opts.grid_max_m, _C1_CURVE_WALLS)
        curve = model_c1_curve(
            forward, walls, alpha, seq.times_s, seq.dt_s, ref, ppt_opts, valid_bins=valid
        )
    tm = blind_frequency_thickness(
        res,
        alpha,
        reference=opts.reference,
        reference_phase_rad=None if opts.reference is not None else ref,
        c1=c1,
        limits=ThicknessLimits(min_m=opts.min_thickness_m),
        valid_bins=valid,
        c1_curve=curve,
    )
    return tm, float(tm.params["c1"])


def beyond_window(tm: ThicknessMap, alpha: float, window_s: float) -> ThicknessMap:
    """Walls whose diffusion time L^2/alpha exceeds four records are unresolved.

    The rear wall shows in a flash response once t > L^2 / (4 alpha) (the first image
    source adds 2 exp(-L^2 / (alpha t)) > 3.7 %); a thicker wall's number is extrapolation.
    """
    beyond = np.isfinite(tm.thickness_m) & (tm.thickness_m**2 / alpha > MAX_WINDOWS * window_s)
    if not beyond.any():
        return tm
    flags, reasons = tm.flags.copy(), tm.reasons.copy()
    flags[beyond] = UNRESOLVED
    reasons[beyond] = Reason.NO_CONTRAST
    return tm.with_flags(flags, reasons)


def depths_from_thickness(
    defects: DefectMap, tm: ThicknessMap, fails: np.ndarray | None = None
) -> DefectMap:
    """Region depths from the thickness map (the wall above a defect, 1-D), not from a blind
    frequency: a step heated to the end has no cooling, whose crossing the rule needs.

    Only pixels the adequacy check accepts (``fails`` False) count; the depth is given when
    they are at least half the region, with the median of their 1-sigma, and not given when
    that exceeds 20 % of it."""
    regions = []
    for i, region in enumerate(defects.regions):
        use = (defects.labels == i + 1) & np.isfinite(tm.thickness_m)
        if fails is not None:
            use &= ~fails
        depth = sigma = None
        if use.sum() * 2 >= region.pixels:
            depth = float(np.median(tm.thickness_m[use]))
            if tm.std_m is not None and np.isfinite(tm.std_m[use]).any():
                sigma = float(np.nanmedian(tm.std_m[use]))
                if sigma > 0.2 * depth:
                    depth = sigma = None
        regions.append(replace(region, depth_m=depth, depth_sigma_m=sigma))
    return replace(defects, regions=tuple(regions))


def merge_flags(
    tm: ThicknessMap,
    adequacy: Adequacy,
    defects: DefectMap,
    signal: np.ndarray,
    sound_misfit: bool,
    lateral: np.ndarray | None = None,
) -> ThicknessMap:
    """Misfitting pixels, lateral flow, a drifting thickness (thermal.adequacy_drift), then
    walls whose 1-sigma exceeds MAX_REL_SIGMA of them become unresolved (every pixel when the
    fitted model misses the sound area's own curve: no wall it gives can be trusted); detected
    defects override
    every flag; pixels without signal are unresolved whatever else was found."""
    flags, reasons = tm.flags.copy(), tm.reasons.copy()
    misfit = (adequacy.fails | sound_misfit) & (reasons < Reason.NO_CONTRAST)
    flags[misfit] = UNRESOLVED
    reasons[misfit] = Reason.MODEL_MISFIT
    if lateral is not None:
        sideways = (np.abs(lateral) > MAX_LATERAL_SHARE) & (reasons < Reason.NO_CONTRAST)
        flags[sideways] = UNRESOLVED
        reasons[sideways] = Reason.LATERAL_FLOW
    if adequacy.drift_fails is not None:  # the curve fits, its halves read different walls
        drift = adequacy.drift_fails & (reasons < Reason.NO_CONTRAST)
        flags[drift] = UNRESOLVED
        reasons[drift] = Reason.THICKNESS_DRIFT
    # after misfit and lateral flow: why the model fails is the more useful reason
    if tm.std_m is not None:
        with np.errstate(invalid="ignore"):
            vague = (tm.std_m > MAX_REL_SIGMA * tm.thickness_m) & (reasons < Reason.NO_CONTRAST)
        flags[vague] = UNRESOLVED
        reasons[vague] = Reason.IMPRECISE
    flags[defects.defects] = DEFECT
    reasons[defects.defects] = Reason.DEFECT_CONTRAST
    flags[~signal] = UNRESOLVED
    reasons[~signal] = Reason.NO_SIGNAL
    return tm.with_flags(flags, reasons)


def display_bin(res: PPTResult, tm: ThicknessMap) -> int:
    """Bin of the exported phase image."""
    fb = tm.blind_freq_hz
    if fb is not None:
        good = fb[np.isfinite(fb) & (fb > 0)]
        return res.bin_of(float(np.median(good))) if good.size else 1
    # Largest image structure over pixel noise: the phase image that shows most.
    spread = res.phase[1:].reshape(res.phase.shape[0] - 1, -1).std(axis=1)
    return int(np.argmax(spread / (phase_noise(res.phase)[1:] + 1e-12))) + 1
