"""Resolved values of :class:`api_schemas.analysis.AnalysisOptionsModel` (no mirror of it).

The options model is the one source of every option and its default; the values it leaves
to the record (``None`` / ``"auto"``) are resolved here, each by one small function, and the
resolved values are reported in the result.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel, MaterialModel
from thermal.boundary import Boundary
from thermal.errors import AnalysisError
from thermal.excitation import Excitation
from thermal.heating import Heating, heating_from_record
from thermal.laminate import paper_cfrp
from thermal.slab import slab_forward
from thermal.thermogram import Thermogram
from thermal.thickness import Forward, quadrupole_forward

__all__ = [
    "PAPER_LAMP_LAG_S",
    "Material",
    "resolved_c1",
    "resolved_extension",
    "resolved_heating",
    "resolved_material",
    "resolved_model",
    "resolved_window",
]

# The paper's halogen lamp: filament plus quartz envelope (thermal.excitation).
PAPER_LAMP_LAG_S = 0.3
# C1 of the window from the pulse start: the 1-D contrast arg coth((1+i) L/mu) first vanishes
# at L/mu = pi/2 whatever the pulse (thermal.thickness.blind). The cooling window keeps the
# PPT literature's 1.82.
C1_FROM_PULSE_START = float(np.pi / 2.0)
C1_COOLING = 1.82
# A step for "the whole record" in the quadrupole model's Excitation (which needs a length).
_LONG_S = 1e7

Window = Literal["cooling", "from_pulse_start"]
Extension = Literal["periodic", "hold"]


@dataclass(frozen=True)
class Material:
    """The forward model's material: what the user gave, or what was fitted."""

    model: Literal["slab", "quadrupole_paper_cfrp", "slab_relative_to_reference"]
    diffusivity_m2s: float
    biot: float = 0.0
    lag_s: float = 0.0
    fitted: bool = False
    sound_thickness_m: float | None = None
    fit_misfit: float | None = None
    # Set when the sound reference is taken as semi-infinite (thermal.analysis_reference): the
    # depths hold for any sound wall at least this thick, m.
    semi_infinite_reference_m: float | None = None

    def forward(self, heating: Heating) -> Forward:
        """Forward model of this material under ``heating`` (times since its start): the same
        object for an equal material and heating, so its curves memoised per model
        (``thermal.thickness.curve_cache``) serve every record analysed with them."""
        return _forward(self, Heating(heating.kind, 0.0, heating.duration_s, self.lag_s))

    def to_schema(self) -> MaterialModel:
        return MaterialModel(
            model=self.model,
            diffusivity_m2s=self.diffusivity_m2s,
            biot=self.biot,
            lag_s=self.lag_s,
            fitted=self.fitted,
            sound_thickness_m=self.sound_thickness_m,
            fit_misfit=self.fit_misfit,
            semi_infinite_reference_m=self.semi_infinite_reference_m,
        )


@lru_cache(maxsize=32)
def _forward(material: Material, lagged: Heating) -> Forward:
    """:meth:`Material.forward` of ``lagged`` (the heating from 0 with the material's lag)."""
    if material.model == "slab":
        return slab_forward(material.diffusivity_m2s, lagged, material.biot)
    pulse = lagged.pulse_s if lagged.pulse_s > 0 else (1e-4 if lagged.kind == "flash" else _LONG_S)
    exc = Excitation(pulse_s=pulse, lag_s=material.lag_s, enforce_bounds=False)
    lam = paper_cfrp()
    if material.diffusivity_m2s != lam.diffusivity_through_m2s:  # a given or fitted material
        lam = lam.with_through_diffusivity(material.diffusivity_m2s)
    return quadrupole_forward(lam, exc, Boundary())


def resolved_model(opts: AnalysisOptionsModel) -> Literal["slab", "quadrupole_paper_cfrp"]:
    """'auto': the slab of the user's diffusivity when given, else the paper laminate."""
    if opts.model == "auto":
        return "slab" if opts.diffusivity_m2s is not None else "quadrupole_paper_cfrp"
    if opts.model == "slab" and opts.diffusivity_m2s is None:
        raise AnalysisError("--model slab needs --diffusivity-m2s (m^2/s, > 0)")
    return opts.model


def resolved_material(opts: AnalysisOptionsModel) -> Material:
    """The material before any fit: the user's diffusivity and lag, or the paper's."""
    model = resolved_model(opts)
    if model == "slab":
        assert opts.diffusivity_m2s is not None
        return Material("slab", opts.diffusivity_m2s, lag_s=opts.lag_s or 0.0)
    lam = paper_cfrp()
    alpha = opts.diffusivity_m2s or lam.diffusivity_through_m2s
    lag = PAPER_LAMP_LAG_S if opts.lag_s is None else opts.lag_s
    return Material("quadrupole_paper_cfrp", alpha, lag_s=lag)


def resolved_heating(thermogram: Thermogram, opts: AnalysisOptionsModel) -> Heating:
    """The user's excitation where given, else the file's (see thermal.heating)."""
    return heating_from_record(thermogram, opts.excitation, opts.pulse_s)


def resolved_window(opts: AnalysisOptionsModel, heating: Heating) -> Window:
    """'auto': from the pulse start for the blind method and a step that never ends."""
    if heating.heats_to_the_end:
        if opts.window == "cooling":
            raise AnalysisError(
                "--window cooling: a step heated to the end of the record has no cooling; "
                "use --window from_pulse_start (or auto)"
            )
        return "from_pulse_start"
    if opts.window == "auto":
        return "from_pulse_start" if opts.method == "blind" else "cooling"
    return opts.window


def resolved_extension(opts: AnalysisOptionsModel, window: Window) -> Extension:
    """'auto': hold for a window from the pulse start, periodic (the plain FFT) otherwise.

    Measured (bench/bench_processing.py): on the cooling of the simulated plates, 'hold' moves
    the phase by 0.2-0.44 rad from the plain FFT and changes the defect contrast by -35 % /
    +18 %, while the model method gets the same thickness either way (its table sees the same
    truncation); so the cooling keeps the peer's phase. From the pulse start, the C1 = pi/2
    theory needs the transform over [0, inf), which only 'hold' approaches.
    """
    if opts.extension != "auto":
        return opts.extension
    return "hold" if window == "from_pulse_start" else "periodic"


def resolved_c1(opts: AnalysisOptionsModel, window: Window) -> float:
    """C1 given, else pi/2 from the pulse start and 1.82 for the cooling."""
    if opts.c1 is not None:
        return opts.c1
    return C1_FROM_PULSE_START if window == "from_pulse_start" else C1_COOLING
