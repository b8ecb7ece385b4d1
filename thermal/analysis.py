"""``analyse(thermogram, options)``: preprocessing, PPT, thickness, adequacy and defects.

Used by the CLI (``thermoplan analyse``) and the service's ``analysis`` job kind. ``options``
is :class:`api_schemas.analysis.AnalysisOptionsModel` itself; its ``auto`` values are resolved
by :mod:`thermal.analysis_options`.

Order: the excitation (file or user) fixes the window; the defect detector runs on the plain
FFT of that window (it needs no model); the material is the user's or is fitted on the sound
area (the reference box, or the pixels the detector left sound); the thickness method runs
with the resulting forward model; the adequacy check marks the pixels that model does not
describe ``unresolved``; defects override every other flag.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from api_schemas.analysis import (
    AnalysisOptionsModel,
)
from thermal.adequacy import (
    MAX_DRIFT,
    MIN_SNR,
    Adequacy,
    model_adequacy,
    signal_to_noise,
    temporal_noise,
)
from thermal.analysis_maps import (
    MAX_WINDOWS,
    beyond_window,
    blind_thickness_map,
    depths_from_thickness,
    display_bin,
    merge_flags,
)
from thermal.analysis_options import (
    Extension,
    Material,
    Window,
    resolved_c1,
    resolved_extension,
    resolved_heating,
    resolved_material,
    resolved_window,
)
from thermal.analysis_reach import within_reach
from thermal.analysis_reference import nominal_reference, semi_infinite_reference
from thermal.analysis_result import AnalysisResult
from thermal.analysis_sound import fit_material, sound_area, sound_curve
from thermal.defect_walls import with_wall_losses
from thermal.defects import (
    DefectMap,
    DefectOptions,
    detect_defects,
    detect_defects_in_time,
    with_depths,
)
from thermal.errors import AnalysisError
from thermal.heating import Heating
from thermal.lateral import lateral_share
from thermal.ppt import PPTOptions, PPTResult, ppt, ppt_sequence
from thermal.preprocess import CoolingSequence, PreprocessOptions, cooling_sequence
from thermal.thermogram import Thermogram
from thermal.thickness import (
    OK,
    UNRESOLVED,
    Forward,
    Reason,
    ThicknessLimits,
    ThicknessMap,
    build_phase_table,
    model_thickness,
)
from thermal.thickness.time_fit import time_domain_thickness

__all__ = ["AnalysisResult", "analyse", "sound_area"]

Progress = Callable[[str, float, str], None]

# Thicknesses of the adequacy grid of the blind method (curves interpolated between them).
_ADEQUACY_GRID = 96


def _pixel_pitch(thermogram: Thermogram, opts: AnalysisOptionsModel) -> float | None:
    """--pixel-pitch-m, else the file's (``pixel_pitch_m``, or pyThermoNDT's ``ds_lat``)."""
    if opts.pixel_pitch_m is not None:
        return opts.pixel_pitch_m
    meta = thermogram.metadata
    sim = meta.get("simulation")
    from_sim = sim.get("ds_lat") if isinstance(sim, dict) else None
    for value in (meta.get("pixel_pitch_m"), from_sim):
        try:
            pitch = float(value) if value is not None else np.nan
        except (TypeError, ValueError):
            continue
        if np.isfinite(pitch) and pitch > 0:
            return pitch
    return None


def _check(opts: AnalysisOptionsModel) -> None:
    if opts.grid_min_m >= opts.grid_max_m:
        raise AnalysisError(
            f"--grid-min-m ({opts.grid_min_m}) must be below --grid-max-m ({opts.grid_max_m})"
        )


def _box_mask(shape: tuple[int, int], box: tuple[int, int, int, int]) -> np.ndarray:
    x0, y0, x1, y1 = box
    h, w = shape
    if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h):
        raise AnalysisError(
            f"--reference {x0},{y0},{x1},{y1} must satisfy 0 <= x0 < x1 <= {w} and "
            f"0 <= y0 < y1 <= {h} (pixels, exclusive ends)"
        )
    mask = np.zeros(shape, dtype=bool)
    mask[y0:y1, x0:x1] = True
    return mask


@dataclass(frozen=True)
class _Setup:
    """The resolved options and the preprocessed window every later stage works on."""

    opts: AnalysisOptionsModel
    heating: Heating
    window: Window
    extension: Extension
    seq: CoolingSequence
    c1: float
    f_max_hz: float
    cool: int  # first frame of the cooling inside the window (0: the window is the cooling)
    signal: np.ndarray  # (h, w) bool: the rise is above the pixel's noise (thermal.adequacy)
    noise: np.ndarray  # (h, w) K: the whole window's temporal noise (thermal.adequacy)


def _setup(thermogram: Thermogram, opts: AnalysisOptionsModel) -> _Setup:
    _check(opts)
    if opts.reference is not None:
        _box_mask(thermogram.shape, opts.reference)  # checked before any work
    heating = resolved_heating(thermogram, opts)
    window = resolved_window(opts, heating)
    pre = PreprocessOptions(
        cold_frames=opts.cold_frames,
        window=window,
        window_start_s=opts.window_start_s,
        window_end_s=opts.window_end_s,
        smoothing_frames=opts.smoothing_frames,
    )
    seq = cooling_sequence(thermogram, pre, heating)
    c1 = resolved_c1(opts, window)
    # Bins above the blind frequency of the table's thinnest wall carry no information.
    alpha = resolved_material(opts).diffusivity_m2s
    f_max = alpha * (2.0 * max(c1, 1.82) / opts.grid_min_m) ** 2 / np.pi
    # The detector and the adequacy check use the cooling wherever there is one.
    cool = seq.pulse.end_index - seq.pulse.start_index if window == "from_pulse_start" else 0
    if seq.frames.shape[0] - cool < 8:
        cool = 0
    noise = temporal_noise(seq.frames)  # the signal check's, and the adequacy check's
    signal = signal_to_noise(seq.frames, noise) >= MIN_SNR
    ext = resolved_extension(opts, window)
    return _Setup(opts, heating, window, ext, seq, c1, f_max, cool, signal, noise)


# Slope images start this many pulse lengths after the heating start: before, the slope
# carries the pulse's own spatial pattern (on Simulation_Data1, a false region at 1.3-1.9).
_FIRST_SLOPE_PULSES = 3.0


def _defects(su: _Setup, alpha: float) -> DefectMap:
    """The detector on the cooling (thermal.defects): the contrast image by default, or the
    plain FFT phase (the peer's image; a window from the pulse start would add the heating's
    own phase to every pixel). Depths from the plain FFT's phase contrast either way."""
    opts, seq = su.opts, su.seq

    def plain_fft() -> PPTResult:
        pp = PPTOptions(max_freq_hz=su.f_max_hz, window=opts.fft_window)
        return ppt(seq.frames[su.cool :], seq.dt_s, pp)

    dopts = DefectOptions(smoothing_px=opts.defect_smoothing_px, threshold=opts.defect_threshold)
    plain = None
    if opts.defect_image == "phase":
        plain = plain_fft()
        found = detect_defects(plain, reference=opts.reference, options=dopts, valid=su.signal)
    else:
        found = detect_defects_in_time(
            seq.frames[su.cool :],
            seq.times_s[su.cool :],
            reference=opts.reference,
            options=dopts,
            valid=su.signal,
            earliest_s=_FIRST_SLOPE_PULSES * su.heating.pulse_s,
        )
    if su.heating.heats_to_the_end or not found.regions:
        return found  # depths from the thickness map (_depths_from_thickness), or no region
    c1 = resolved_c1(opts, "cooling") if su.cool or su.window == "cooling" else su.c1
    # the plain FFT only where a region needs its depth (a sound view needs none)
    plain = plain if plain is not None else plain_fft()
    return with_depths(found, plain, opts.reference, alpha, c1)


def _model(su: _Setup, defects: DefectMap, shape: tuple[int, int]) -> tuple[Material, Forward]:
    """The material (given, or fitted on the sound area) and the forward model of every stage:
    the plain one, or the sound area's curve as the input (thermal.analysis_reference)."""
    opts, seq = su.opts, su.seq
    material = resolved_material(opts)
    plain = material, material.forward(su.heating)
    if not opts.fit_material and opts.nominal_thickness_m is None:
        return _semi_infinite_or_plain(su, defects, shape, material) or plain
    sound = (
        _box_mask(shape, opts.reference) if opts.reference else sound_area(seq, su.signal, defects)
    )
    if opts.fit_material:
        # with a nominal, the fit took the diffusivity from it
        material = fit_material(seq, su.heating, material, sound, opts)
        return material, material.forward(su.heating)
    assert opts.nominal_thickness_m is not None
    return nominal_reference(
        seq.times_s,
        sound_curve(seq, sound),
        su.heating,
        material,
        opts.nominal_thickness_m,
        opts.max_misfit,
    )


def _semi_infinite_or_plain(
    su: _Setup, defects: DefectMap, shape: tuple[int, int], material: Material
) -> tuple[Material, Forward] | None:
    """Without a nominal or a fit: the semi-infinite sound reference of a step heated to the
    end (thermal.analysis_reference), or None (the plain model; also when the view holds no
    sound area, e.g. a 1-D probe record)."""
    opts = su.opts
    if opts.method != "model" or material.model != "slab" or not su.heating.heats_to_the_end:
        return None
    if opts.reference is not None:
        sound = _box_mask(shape, opts.reference)
    else:
        try:
            sound = sound_area(su.seq, su.signal, defects)
        except AnalysisError:
            return None
    curve = sound_curve(su.seq, sound)
    grid = (opts.grid_min_m, opts.grid_max_m)
    return semi_infinite_reference(
        su.seq.times_s, curve, su.heating, material, grid, opts.max_misfit
    )


# Gaussian smoothing (px) of the early-frame amplitude of the time-domain fit: its 5 frames'
# noise (~1 % at 45 mK on the Plexiglas record) otherwise reads as a wall (the 3 mm hole's
# centre scattered 2.6-5.2 mm, 1-sigma 0.75 mm; 1 px: 0.29 mm). Lamp and emissivity patterns
# vary over more than a pixel.
_AMP_PX = 1.0


def _thickness(
    su: _Setup, res: PPTResult, material: Material, forward: Forward, ppt_opts: PPTOptions
) -> tuple[ThicknessMap, float, np.ndarray]:
    """Thickness map, the C1 used and the grid of the adequacy check."""
    opts, seq = su.opts, su.seq
    limits = ThicknessLimits(min_m=opts.min_thickness_m)
    grid = np.linspace(opts.grid_min_m, opts.grid_max_m, opts.grid_size)
    c1 = su.c1
    if opts.method == "blind":
        alpha = material.diffusivity_m2s
        tm, c1 = blind_thickness_map(seq, res, forward, alpha, c1, ppt_opts, su.heating, opts)
        grid = np.geomspace(opts.grid_min_m, opts.grid_max_m, _ADEQUACY_GRID)
    elif material.model == "slab_relative_to_reference":
        tm = time_domain_thickness(
            seq.frames, seq.times_s, forward, grid, limits=limits, amplitude_smoothing_px=_AMP_PX
        )
        alpha = material.diffusivity_m2s
        tm = within_reach(tm, seq.frames, seq.times_s, forward, grid, su.noise, alpha, _AMP_PX)
    else:
        table = build_phase_table(forward, grid, seq.times_s, seq.dt_s, ppt_opts)
        tm = model_thickness(res, table, limits=limits)
    return beyond_window(tm, material.diffusivity_m2s, float(seq.times_s[-1])), c1, grid


def _checked(
    su: _Setup,
    tm: ThicknessMap,
    forward: Forward,
    grid: np.ndarray,
    defects: DefectMap,
    material: Material,
    lateral: np.ndarray | None = None,
) -> tuple[ThicknessMap, Adequacy, DefectMap]:
    """The adequacy check, the defects' depths (step) and the merged flags."""
    seq, opts = su.seq, su.opts
    # On the cooling where there is one: during the heating the pulse's exact shape, which
    # no thickness changes, would dominate the residual.
    adequacy = model_adequacy(
        seq.frames[su.cool :],
        seq.times_s[su.cool :],
        tm.thickness_m,
        forward,
        grid,
        max_misfit=opts.max_misfit,
        cold_frames=seq.cold_frames_used,
        noise_k=su.noise if su.cool == 0 else None,  # the same frames: computed once
        drift_after_s=_FIRST_SLOPE_PULSES * su.heating.pulse_s,  # as the defect slopes
        # the drift reads the wall from the curve's shape (amplitude free), which the fit
        # relative to the reference does not (its amplitude is set on the early frames)
        max_drift=None if material.model == "slab_relative_to_reference" else MAX_DRIFT,
    )
    if adequacy.sigma_m is not None:
        sigma = adequacy.sigma_m if tm.std_m is None else np.fmax(adequacy.sigma_m, tm.std_m)
        tm = replace(tm, std_m=np.where(np.isfinite(tm.thickness_m), sigma, np.nan))
    if su.heating.heats_to_the_end:
        defects = depths_from_thickness(defects, tm, adequacy.fails)
    # The fit's own residual on the sound curve is the energy balance of the whole record: on
    # example-data2 (in-plane conductivity 16x the through-thickness one, so the ROI's late
    # curve is lateral flow, not a loss) the best 1-D fit misses by 2.1 % and its wall is
    # +6 to +8 %, so it is reported as model_misfit, not as a thickness.
    sound_misfit = bool(material.fitted and (material.fit_misfit or 0.0) > opts.max_misfit)
    merged = merge_flags(tm, adequacy, defects, su.signal, sound_misfit, lateral)
    if _sound_beyond_reach(su, material):
        halo = max(1, int(np.ceil(2 * opts.defect_smoothing_px)))  # the time detector's
        ok, walls = merged.flags == OK, merged.thickness_m
        more = with_wall_losses(defects, ok, DefectOptions().min_pixels, halo, walls)
        if more is not defects:
            defects = depths_from_thickness(more, tm, adequacy.fails)
            merged = merge_flags(tm, adequacy, defects, su.signal, sound_misfit, lateral)
        # An "ok" wall left is on a region's flank (or a speck below min_pixels): the heat
        # that region holds reaches it sideways, so its number is that heat's, not a wall's.
        flank = merged.flags == OK
        flags, reasons = merged.flags.copy(), merged.reasons.copy()
        flags[flank], reasons[flank] = UNRESOLVED, Reason.LATERAL_FLOW
        merged = merged.with_flags(flags, reasons)
    return merged, adequacy, defects


def _sound_beyond_reach(su: _Setup, material: Material) -> bool:
    """The sound area's curve is the model's input and its wall (semi-infinite, or the typed
    nominal) lies beyond the record's reach: every resolved wall is a wall loss
    (thermal.defect_walls)."""
    if material.model != "slab_relative_to_reference":
        return False
    if material.semi_infinite_reference_m is not None:
        return True
    nominal = su.opts.nominal_thickness_m
    reach = np.sqrt(MAX_WINDOWS * material.diffusivity_m2s * float(su.seq.times_s[-1]))
    return nominal is not None and nominal >= reach


def analyse(
    thermogram: Thermogram,
    options: AnalysisOptionsModel | None = None,
    progress: Progress | None = None,
) -> AnalysisResult:
    """Cold-frame subtraction, PPT, thickness, adequacy and defect maps of ``thermogram``.

    Raises
    ------
    AnalysisError
        Options out of range (the message names the CLI flag), too short a window, no
        excitation known, or no forward model for the method.
    """
    opts = options or AnalysisOptionsModel()
    report = progress or (lambda _s, _f, _m: None)
    t0 = time.perf_counter()
    su = _setup(thermogram, opts)
    seq = su.seq
    report("preprocess", 0.0, f"{su.heating.kind} heating, {su.window} window")
    report("defects", 0.1, f"{opts.defect_image} against the sound area")
    defects = _defects(su, resolved_material(opts).diffusivity_m2s)
    report("material", 0.2, "fitted on the sound area" if opts.fit_material else "as given")
    material, forward = _model(su, defects, thermogram.shape)
    ppt_opts = PPTOptions(
        window=opts.fft_window,
        zero_pad_factor=opts.zero_pad_factor,
        max_freq_hz=su.f_max_hz,
        extension=su.extension,
    )
    report("ppt", 0.3, f"{seq.frames.shape[0]} frames, up to {su.f_max_hz:.3g} Hz")
    res = ppt_sequence(seq, ppt_opts)
    report("thickness", 0.5, opts.method)
    tm, c1, grid = _thickness(su, res, material, forward, ppt_opts)
    report("adequacy", 0.8, "time-domain residual against the model")
    pitch = _pixel_pitch(thermogram, opts)
    lateral = (
        None
        if pitch is None
        else lateral_share(seq.frames, seq.times_s, pitch, material.diffusivity_m2s)
    )
    tm, adequacy, defects = _checked(su, tm, forward, grid, defects, material, lateral)
    k = display_bin(res, tm)
    report("done", 1.0, "analysis finished")
    return AnalysisResult(
        options=opts,
        heating=su.heating,
        window=su.window,
        extension=su.extension,
        sequence=seq,
        ppt=res,
        thickness=tm,
        defects=defects,
        adequacy=adequacy,
        material=material,
        display_phase=res.phase[k],
        display_freq_hz=float(res.freqs_hz[k]),
        c1=float(c1),
        frame_rate_hz=thermogram.frame_rate_hz,
        wall_time_s=time.perf_counter() - t0,
        pixel_pitch_m=pitch,
        lateral_share=lateral,
    )
