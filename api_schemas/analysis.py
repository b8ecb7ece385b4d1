"""Thermogram analysis: options and result of PPT + thickness + defects (``analysis`` job kind).

:class:`AnalysisOptionsModel` is the options object ``thermal.analysis.analyse`` takes; each
default and its reason stand in the field's description. Values written ``None`` / ``"auto"``
are resolved by small functions in ``thermal.analysis_options`` from the record and the other
options; the resolved values are reported in :class:`AnalysisResultModel`.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen

__all__ = [
    "AnalysisOptionsModel",
    "AnalysisResultModel",
    "DefectRegionModel",
    "DefectSummaryModel",
    "ExcitationSignalModel",
    "MaterialModel",
    "PulseModel",
    "ThicknessSummaryModel",
]


class AnalysisOptionsModel(Frozen):
    """How a thermogram is turned into phase, thickness and defect maps (SI units)."""

    method: Literal["model", "blind"] = Field(
        default="model",
        description="'model' (default): per-pixel fit of the phase spectrum with the 1-D model "
        "through the same window and PPT as the data (< 1 % on adiabatic slabs 0.8-4.5 mm at "
        "50 mK); 'blind': the paper's blind frequency, z = c1 sqrt(alpha / (pi f_b)) (< 3 % on "
        "the same slabs at 20 Hz / 60 s and 10 Hz / 150 s).",
    )
    model: Literal["auto", "slab", "quadrupole_paper_cfrp"] = Field(
        default="auto",
        description="Forward model of every method (the reference-free reference, the C1 "
        "calibration, the model table, the adequacy check): 'slab' is a homogeneous slab of "
        "diffusivity_m2s driven by the record's excitation (losses/lag when fitted); "
        "'quadrupole_paper_cfrp' the paper's painted CFRP laminate; 'auto': slab when "
        "diffusivity_m2s is given, else the paper laminate.",
    )
    diffusivity_m2s: float | None = Field(
        default=None,
        gt=0,
        description="Through-thickness diffusivity in m^2/s, used by every method; default: "
        "the paper laminate's (model='quadrupole_paper_cfrp'), required for model='slab'.",
    )
    excitation: Literal["flash", "pulse", "step"] | None = Field(
        default=None,
        description="How the record was heated; default: from the file (pyThermoNDT "
        "ExcitationSignal/SimulationParameter, our HDF5/NPZ/MAT pulse fields). 'step': on from "
        "the heating start to the end of the record, or for pulse_s.",
    )
    pulse_s: float | None = Field(
        default=None, gt=0, description="Pulse length / step on-time, s; default: the file's."
    )
    lag_s: float | None = Field(
        default=None,
        ge=0,
        description="First-order lag of the absorbed flux, s; default 0 for the slab (an "
        "ideal source, as in a simulation or a flash), 0.3 s (a halogen lamp) for the paper "
        "laminate; fitted when fit_material and the excitation is a pulse or step.",
    )
    fit_material: bool = Field(
        default=False,
        description="Fit the slab's free parameters (diffusion time, losses as a Biot number, "
        "lamp lag) on the sound reference area's mean curve (thermal.material_fit); the "
        "diffusivity too when nominal_thickness_m is given.",
    )
    pixel_pitch_m: float | None = Field(
        default=None,
        gt=0,
        description="Pixel pitch on the part, m (default: the file's, e.g. pyThermoNDT's "
        "ds_lat). With it, pixels whose late rise is >= 5 % lateral flow (the spatial "
        "Laplacian of the time-integrated frames, thermal.lateral) are 'unresolved' "
        "(lateral_flow); without it lateral flow is not checked.",
    )
    nominal_thickness_m: float | None = Field(
        default=None,
        gt=0,
        description="Known wall thickness of the sound reference, m. With fit_material the "
        "diffusivity is fitted from it (alpha = L^2 / tau); without it the sound area's own "
        "curve becomes the model's input, so the lamp's real time course (warm-up, drift over "
        "a long step) is taken from the data, not assumed. The sound area is the reference "
        "box, or found automatically (thermal.analysis.sound_area: pixels with signal, off "
        "the defects, with the typical late rise). Without it, a step heated to the end whose "
        "stated slab misses the sound curve takes that curve as the input with the sound wall "
        "semi-infinite (thermal.analysis_reference).",
    )
    c1: float | None = Field(
        default=None,
        gt=0,
        description="Blind-frequency constant C1; default: without --reference, C1 measured on "
        "the model per blind frequency with the record's sampling and window "
        "(thermal.thickness.model_c1_curve; pi/2, exact for a continuous record from the "
        "pulse start, read a 0.8 mm wall 14 % thin at 10 Hz); with --reference pi/2 for the "
        "window from the pulse start, 1.82 (the PPT literature value) for the cooling window.",
    )
    calibrate_c1: bool = Field(
        default=False,
        description="Replace c1 by the value that makes the model exact, fitted only over the "
        "thicknesses this record resolves (thermal.thickness.blind.resolvable_thicknesses).",
    )
    reference: tuple[int, int, int, int] | None = Field(
        default=None,
        description="Sound reference area (x0, y0, x1, y1) in pixels, exclusive ends; "
        "default: reference-free (the model's semi-infinite phase), and for defects, the "
        "material fit and nominal_thickness_m the sound area found automatically.",
    )
    cold_frames: int = Field(default=40, ge=0, description="Cold frames averaged (40).")
    window: Literal["auto", "cooling", "from_pulse_start"] = Field(
        default="auto",
        description="PPT window start: 'cooling' after the pulse end (classic PPT); "
        "'from_pulse_start' with the heating included, so the input cancels in the phase "
        "contrast; 'auto': from_pulse_start for the blind method and for step heating (there "
        "is no cooling), cooling for the model method.",
    )
    window_start_s: float | None = Field(
        default=None, description="Analysis window start after the pulse start, s."
    )
    window_end_s: float | None = Field(
        default=None, description="Analysis window end after the pulse start, s."
    )
    smoothing_frames: int = Field(default=0, ge=0, description="Moving-average length, frames.")
    zero_pad_factor: int = Field(default=4, ge=1, le=16, description="FFT length / window length.")
    extension: Literal["auto", "periodic", "hold"] = Field(
        default="auto",
        description="'periodic' is the plain DFT (pyThermoNDT's phase, to < 1e-5 rad); 'hold' "
        "extends the record by its last level, approaching the transform over [0, inf) that "
        "the blind theory with C1 = pi/2 assumes. 'auto': hold for a window from the pulse "
        "start, periodic for the cooling (the model table sees the same truncation, and the "
        "phase stays the peer's; bench/bench_processing.py measures both).",
    )
    fft_window: Literal["rect", "hann", "hamming", "blackman", "tukey"] = Field(
        default="rect", description="Taper applied before the FFT."
    )
    min_thickness_m: float | None = Field(
        default=None,
        gt=0,
        description="The part's design minimum, m: resolved walls thinner are flagged 'thin'; "
        "default: none (a guessed limit flags real walls).",
    )
    grid_min_m: float = Field(default=0.15e-3, gt=0, description="Model table lower end, m.")
    grid_max_m: float = Field(default=10e-3, gt=0, description="Model table upper end, m.")
    grid_size: int = Field(default=240, ge=3, le=5000, description="Model table entries.")
    max_misfit: float = Field(
        default=0.02,
        gt=0,
        description="Adequacy check: a pixel whose time-domain residual against the 1-D model "
        "exceeds this share of its signal (and 3x its noise) is 'unresolved' (model_misfit); "
        "so is a pixel whose 9 x 9 px neighbourhood's pooled residual is not shown below it "
        "(equivalence test, false-accept rate 1e-3 at this misfit, whatever the noise). "
        "0.02: the simulated plates of pyThermoNDT fit to 1.0-1.7 %, the one with losses "
        "(example-data2) misfits by 2.6-3.2 %.",
    )
    defect_image: Literal["log_slope", "phase"] = Field(
        default="log_slope",
        description="Image the defect rule scores (thermal.defects): 'log_slope' (default), "
        "d ln T / d ln t over a factor 2 in time at the time of maximum contrast (a defect "
        "holding the heat cools more slowly; independent of absorbed energy and emissivity; "
        "on pyThermoNDT's example-data2 AUC 0.98 where the phase's FE mesh pattern gives "
        "0.66); 'phase', the plain FFT phase at bin 1 (pyThermoNDT's image).",
    )
    defect_threshold: float = Field(
        default=3.0,
        gt=0,
        description="Defect rule: robust z of the image against the sound area above this is "
        "a defect (3: 0.13 % of a Gaussian sound area; a region also needs a 5-sigma peak).",
    )
    defect_smoothing_px: float = Field(
        default=3.0, ge=0, description="Gaussian smoothing of the defect image, px."
    )


class ExcitationSignalModel(Frozen):
    """The excitation the analysis used."""

    kind: Literal["flash", "pulse", "step"]
    start_s: float = Field(description="Heating start on the file's time axis, s.")
    duration_s: float | None = Field(description="Pulse length / step on-time, s (None: all).")
    lag_s: float = Field(description="First-order lag of the absorbed flux, s.")
    source: Literal["metadata", "user", "detected"]


class PulseModel(Frozen):
    """Heating timing used by the analysis."""

    start_s: float = Field(description="Heating start on the file's time axis, s.")
    window_start_s: float = Field(description="First analysed frame, s after the heating start.")
    window_end_s: float = Field(description="Last analysed frame, s after the heating start.")
    frames: int = Field(description="Frames in the analysis window.")
    source: Literal["metadata", "detected"] = Field(description="Where the timing came from.")
    step_heating: bool = Field(description="True when the record is still heating at its end.")
    window: Literal["cooling", "from_pulse_start"] = Field(
        default="cooling", description="Where the analysis window started (resolved option)."
    )
    extension: Literal["periodic", "hold"] = Field(
        default="periodic", description="Resolved PPT extension."
    )


class MaterialModel(Frozen):
    """Material of the forward model (fitted values when ``fitted``)."""

    model: Literal["slab", "quadrupole_paper_cfrp", "slab_relative_to_reference"] = Field(
        description="'slab_relative_to_reference': the sound reference's own curve is the "
        "input of a slab model (thermal.slab.reference_forward)."
    )
    diffusivity_m2s: float
    biot: float = Field(default=0.0, description="Losses h L / k on both faces (0: adiabatic).")
    lag_s: float = Field(default=0.0, description="Lag of the absorbed flux, s.")
    fitted: bool = False
    sound_thickness_m: float | None = Field(
        default=None, description="sqrt(alpha tau) of the fitted sound reference, m."
    )
    fit_misfit: float | None = Field(
        default=None, description="rms residual / rms signal of the fit on the sound area."
    )
    semi_infinite_reference_m: float | None = Field(
        default=None,
        description="Set when the sound reference was taken as semi-infinite (no "
        "nominal_thickness_m, a step heated to the end whose stated slab misses the sound "
        "area's curve: thermal.analysis_reference): the depths hold for any sound wall at "
        "least this thick (sqrt(4 alpha t_end), the thickest wall the record resolves), m.",
    )


class ThicknessSummaryModel(Frozen):
    """Pixel counts per flag and per reason, statistics of the OK thickness (mm for people)."""

    method: str
    pixels: int
    ok: int
    thin: int
    defect: int
    unresolved: int
    reasons: dict[str, int] = Field(description="Pixels per reason code (flags.npy's why).")
    median_mm: float | None
    p05_mm: float | None
    p95_mm: float | None
    mean_confidence: float
    median_misfit: float | None = Field(
        default=None, description="Median adequacy misfit (rms residual / rms signal)."
    )
    median_pooled_misfit: float | None = Field(
        default=None,
        description="Median systematic relative residual of the pixels' neighbourhoods (the "
        "pooled adequacy test's estimate, noise removed; thermal.adequacy).",
    )
    median_sigma_mm: float | None = Field(
        default=None,
        description="Median 1-sigma of the OK thickness, mm (thickness_sigma_m.npy: noise "
        "and the neighbourhood's systematic residual).",
    )
    flag_codes: dict[str, str] = Field(
        default_factory=dict, description="flags.npy value -> flag name."
    )
    reason_codes: dict[str, str] = Field(
        default_factory=dict, description="reasons.npy value -> reason name."
    )


class DefectRegionModel(Frozen):
    """One connected defect region."""

    pixels: int
    centroid_px: tuple[float, float] = Field(description="(x, y) in pixels.")
    depth_m: float | None = Field(description="From its blind frequency, m (None: unresolved).")
    depth_sigma_m: float | None = Field(
        default=None,
        description="1-sigma of depth_m, m (a depth whose 1-sigma exceeds 20 % is not given).",
    )


class DefectSummaryModel(Frozen):
    """The defect map (``defects.npy``, ``defect_score.npy``) in numbers."""

    pixels: int
    threshold: float
    image: Literal["log_slope", "phase"] = Field(description="The image scored.")
    bin_freq_hz: float | None = Field(description="Frequency of the phase image, Hz (phase).")
    time_s: float | None = Field(
        description="Start time of the slope image since the heating start, s (log_slope)."
    )
    reference: Literal["box", "estimated"]
    regions: list[DefectRegionModel]


class AnalysisResultModel(Frozen):
    """Summary of an analysis (the arrays are artifacts: phase.npy, thickness_m.npy, ...)."""

    kind: Literal["analysis"] = "analysis"

    shape: tuple[int, int] = Field(description="Image size (h, w) in pixels.")
    frame_rate_hz: float
    cold_frames_used: int
    excitation: ExcitationSignalModel
    pulse: PulseModel
    n_fft: int = Field(description="FFT length after zero padding.")
    df_hz: float = Field(description="Frequency spacing 1/(n_fft*dt), Hz.")
    max_freq_hz: float = Field(description="Highest frequency kept, Hz.")
    display_freq_hz: float = Field(description="Frequency of the exported phase image, Hz.")
    material: MaterialModel
    diffusivity_m2s: float
    c1: float
    reference: tuple[int, int, int, int] | None
    thickness: ThicknessSummaryModel
    defects: DefectSummaryModel
    median_blind_freq_hz: float | None = Field(default=None, description="Blind method only.")
    pixel_pitch_m: float | None = Field(
        default=None, description="Pitch the lateral-flow check used, m (None: not checked)."
    )
    wall_time_s: float = Field(description="Wall time of the analysis, s.")
