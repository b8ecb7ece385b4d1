"""Thermogram analysis: options and result of PPT + thickness (``analysis`` job kind)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen

__all__ = ["AnalysisOptionsModel", "AnalysisResultModel", "PulseModel", "ThicknessSummaryModel"]


class AnalysisOptionsModel(Frozen):
    """How a thermogram is turned into phase and thickness maps (SI units)."""

    method: Literal["blind", "model"] = Field(
        default="blind",
        description="'blind': blind frequency, z = c1*sqrt(alpha/(pi f_b)); 'model': per-pixel "
        "fit of the phase spectrum with the 1-D model (quadrupole or adiabatic slab).",
    )
    model: Literal["quadrupole_paper_cfrp", "adiabatic_slab"] = Field(
        default="quadrupole_paper_cfrp",
        description="Forward model of the reference-free phase, the C1 calibration and the "
        "'model' method: the paper's painted CFRP laminate (quadrupole) or a bare adiabatic slab.",
    )
    diffusivity_m2s: float | None = Field(
        default=None,
        gt=0,
        description="Through-thickness diffusivity in m^2/s; default: the laminate's "
        "(required for model='adiabatic_slab').",
    )
    c1: float = Field(
        default=1.82,
        gt=0,
        description="Blind-frequency constant C1 (1.82, the PPT literature value). With "
        "window='from_pulse_start' the ideal 1-D value is pi/2 = 1.571 for any pulse; "
        "calibrate_c1 gives 1.616 for the paper's laminate and sequence.",
    )
    calibrate_c1: bool = Field(
        default=False, description="Replace c1 by the value that makes the model exact."
    )
    reference: tuple[int, int, int, int] | None = Field(
        default=None,
        description="Sound reference area (x0, y0, x1, y1) in pixels, exclusive ends; "
        "default: reference-free against the model's semi-infinite phase.",
    )
    cold_frames: int = Field(default=40, ge=0, description="Cold frames averaged (40).")
    window: Literal["auto", "cooling", "from_pulse_start"] = Field(
        default="auto",
        description="PPT window start: 'cooling' after the pulse end (classic PPT); "
        "'from_pulse_start' with the heating included, so the lamp input cancels in the phase "
        "contrast (C1 ~ pi/2 for any pulse length; needs extension='hold'); 'auto' (default): "
        "from_pulse_start for method='blind', cooling for method='model'.",
    )
    window_start_s: float | None = Field(
        default=None, description="Analysis window start after the pulse start, s."
    )
    window_end_s: float | None = Field(
        default=None, description="Analysis window end after the pulse start, s."
    )
    smoothing_frames: int = Field(default=0, ge=0, description="Moving-average length, frames.")
    zero_pad_factor: int = Field(default=4, ge=1, le=16, description="FFT length / window length.")
    extension: Literal["periodic", "hold"] = Field(
        default="hold",
        description="'hold' extends the record by its last level (no wrap-around jump); "
        "'periodic' is the plain DFT.",
    )
    fft_window: Literal["rect", "hann", "hamming", "blackman", "tukey"] = Field(
        default="rect", description="Taper applied before the FFT."
    )
    min_thickness_m: float = Field(
        default=0.8e-3, gt=0, description="Lower limit: thinner is flagged (delamination/crack), m."
    )
    grid_min_m: float = Field(default=0.15e-3, gt=0, description="Model table lower end, m.")
    grid_max_m: float = Field(default=10e-3, gt=0, description="Model table upper end, m.")
    grid_size: int = Field(default=240, ge=3, le=5000, description="Model table entries.")
    lag_s: float = Field(default=0.3, ge=0, description="Lamp lag time constant for the model, s.")
    pulse_s: float | None = Field(
        default=None, gt=0, description="Pulse length, s; default: from the file or detected."
    )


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


class ThicknessSummaryModel(Frozen):
    """Pixel counts per flag and statistics of the resolved thickness (mm for people)."""

    method: str
    pixels: int
    ok: int
    delamination: int
    crack: int
    unresolved: int
    median_mm: float | None
    p05_mm: float | None
    p95_mm: float | None
    mean_confidence: float


class AnalysisResultModel(Frozen):
    """Summary of an analysis (the arrays are artifacts: phase.npy, thickness_m.npy)."""

    kind: Literal["analysis"] = "analysis"

    shape: tuple[int, int] = Field(description="Image size (h, w) in pixels.")
    frame_rate_hz: float
    cold_frames_used: int
    pulse: PulseModel
    n_fft: int = Field(description="FFT length after zero padding.")
    df_hz: float = Field(description="Frequency spacing 1/(n_fft*dt), Hz.")
    max_freq_hz: float = Field(description="Highest frequency kept, Hz.")
    display_freq_hz: float = Field(description="Frequency of the exported phase image, Hz.")
    diffusivity_m2s: float
    c1: float
    reference: tuple[int, int, int, int] | None
    thickness: ThicknessSummaryModel
    median_blind_freq_hz: float | None = Field(default=None, description="Blind method only.")
    seconds: float = Field(description="Wall time of the analysis, s.")
