"""Thermal simulation: the SPEC of ``thermoplan simulate`` / the ``simulation`` job, and its summary.

SI units throughout (m, s, K, W); the unit of each field is in its name and description.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.common import Frozen
from api_schemas.lamp import DEFAULT_BEAM, DEFAULT_LAMP, PAPER_PROTOCOL, LampBeamModel
from api_schemas.rules import all_of, exactly_one_of

__all__ = [
    "BoundaryModel",
    "ExcitationModel",
    "FootprintModel",
    "GaussianFootprintModel",
    "LaminateModel",
    "LayerModel",
    "PatchModel",
    "SamplingModel",
    "SimulationSpecModel",
    "TableFootprintModel",
    "ThermogramSummaryModel",
]


class LayerModel(Frozen):
    """One layer of the stack, front (heated) face first."""

    thickness_m: float = Field(gt=0, description="Layer thickness in m.")
    conductivity_w_mk: float = Field(gt=0, description="Through-thickness conductivity in W/(m K).")
    conductivity_along_w_mk: float | None = Field(
        default=None,
        gt=0,
        description="In-plane conductivity along the fibres in W/(m K); "
        "default: isotropic (the through-thickness value).",
    )
    conductivity_across_w_mk: float | None = Field(
        default=None,
        gt=0,
        description="In-plane conductivity across the fibres in W/(m K); "
        "default: the through-thickness value.",
    )
    density_kg_m3: float = Field(gt=0, description="Density in kg/m^3.")
    heat_capacity_j_kgk: float = Field(gt=0, description="Specific heat in J/(kg K).")
    orientation_rad: float = Field(
        default=0.0, description="Fibre angle from the laminate's local x axis, rad."
    )
    coating: bool = Field(
        default=False, description="True for paint: kept when the laminate thickness is scaled."
    )
    name: str = Field(default="", description="Label.")


class LaminateModel(Frozen):
    """The stack: explicit layers, or a named preset (exactly one of them)."""

    model_config = ConfigDict(json_schema_extra=all_of(exactly_one_of("layers", "preset")))

    layers: list[LayerModel] | None = Field(
        default=None, min_length=1, description="Layers, front face first."
    )
    preset: Literal["paper_cfrp"] | None = Field(
        default=None, description="'paper_cfrp': 0.11 mm black paint over [0/90]s CFRP plies."
    )
    thickness_m: float | None = Field(
        default=None,
        gt=0,
        description="Total thickness in m (paint included) for a preset, "
        "or to rescale the plies of explicit layers; default 2.11 mm for the preset.",
    )

    @model_validator(mode="after")
    def _one_source(self) -> LaminateModel:
        if (self.layers is None) == (self.preset is None):
            raise ValueError("give exactly one of 'layers' or 'preset'")
        return self


class GaussianFootprintModel(Frozen):
    """Gaussian lamp spot on the plane normal to the lamp axis at the reference standoff
    (defaults: the contract lamp's beam widths projected at its standoff)."""

    kind: Literal["gaussian"] = "gaussian"
    sigma_x_m: float = Field(
        default=DEFAULT_BEAM.standoff_m * math.tan(DEFAULT_BEAM.sigma_along_rad),
        gt=0,
        description="Spot width along x in m.",
    )
    sigma_y_m: float = Field(
        default=DEFAULT_BEAM.standoff_m * math.tan(DEFAULT_BEAM.sigma_across_rad),
        gt=0,
        description="Spot width along y in m.",
    )
    efficiency: float = Field(
        default=DEFAULT_BEAM.efficiency,
        gt=0,
        le=1,
        description="Fraction of the electrical power reaching the reference plane as irradiance.",
    )
    standoff_m: float = Field(
        default=DEFAULT_BEAM.standoff_m, gt=0, description="Reference standoff in m."
    )


class TableFootprintModel(Frozen):
    """Measured irradiance map per electrical W, bilinearly interpolated (0 outside)."""

    kind: Literal["table"] = "table"
    x_m: list[float] = Field(min_length=2, description="Increasing x positions in m.")
    y_m: list[float] = Field(min_length=2, description="Increasing y positions in m.")
    w_m2_per_w: list[list[float]] = Field(
        description="Irradiance per W in W/m^2/W, rows over y, columns over x."
    )
    standoff_m: float = Field(
        default=DEFAULT_BEAM.standoff_m, gt=0, description="Measurement standoff in m."
    )


FootprintModel = Annotated[
    LampBeamModel | GaussianFootprintModel | TableFootprintModel, Field(discriminator="kind")
]


class ExcitationModel(Frozen):
    """Halogen lamp pulse (Table 1 bounds: 100-500 W, 2-20 s, unless enforce_bounds=false)."""

    power_w: float = Field(
        default=DEFAULT_LAMP.power_w, gt=0, description="Electrical lamp power in W."
    )
    pulse_s: float = Field(
        default=PAPER_PROTOCOL.pulse_s, gt=0, description="Trigger duration in s."
    )
    absorbed_fraction: float = Field(
        default=0.9, gt=0, le=1, description="Fraction of the irradiance absorbed."
    )
    footprint: FootprintModel | None = Field(
        default=None,
        description="Spatial distribution; default the lamp's beam (api_schemas.lamp) at its "
        "reference standoff.",
    )
    absorbed_flux_w_m2: float | None = Field(
        default=None,
        gt=0,
        description="Uniform absorbed flux in W/m^2; replaces the "
        "footprint (and makes power/absorbed_fraction nominal).",
    )
    lag_s: float = Field(default=DEFAULT_LAMP.lag_s, ge=0, description="First-order lamp lag in s.")
    start_s: float = Field(
        default=0.0, ge=0, description="Trigger delay after the last cold frame in s."
    )
    enforce_bounds: bool = Field(default=True, description="Check the Table 1 bounds.")


class BoundaryModel(Frozen):
    """Convection and radiation losses; zero h and emissivity give the adiabatic case."""

    h_w_m2k: float = Field(
        default=10.0, ge=0, description="Convection coefficient in W/(m^2 K), both faces."
    )
    h_back_w_m2k: float | None = Field(
        default=None, ge=0, description="Back-face convection in W/(m^2 K); default h_w_m2k."
    )
    emissivity: float = Field(default=0.85, ge=0, le=1, description="Front-face emissivity.")
    emissivity_back: float | None = Field(
        default=None, ge=0, le=1, description="Back-face emissivity; default the front's."
    )
    ambient_k: float = Field(default=292.88, gt=0, description="Ambient temperature in K.")


class SamplingModel(Frozen):
    """Camera sampling (Table 1: 5-50 Hz, unless enforce_bounds=false)."""

    frame_rate_hz: float = Field(
        default=PAPER_PROTOCOL.frame_rate_hz, gt=0, description="Frame rate in Hz."
    )
    duration_s: float = Field(
        default=PAPER_PROTOCOL.pulse_s + PAPER_PROTOCOL.cooling_s,
        gt=0,
        description="Recording after the cold frames (pulse + cooling), s.",
    )
    cold_frames: int = Field(
        default=PAPER_PROTOCOL.cold_frames, ge=0, description="Frames recorded before the pulse."
    )
    enforce_bounds: bool = Field(default=True, description="Check the frame-rate bounds.")


class PatchModel(Frozen):
    """Test patch for model='fe3d' (a part mesh patch is given through the Python API)."""

    kind: Literal["flat", "tube"] = Field(default="flat", description="Patch shape.")
    width_m: float = Field(default=0.12, gt=0, description="Flat: width in m.")
    height_m: float = Field(default=0.12, gt=0, description="Flat: height in m.")
    radius_m: float = Field(default=0.02, gt=0, description="Tube: outer radius in m.")
    length_m: float = Field(default=0.12, gt=0, description="Tube: length in m.")
    element_size_m: float = Field(default=0.005, gt=0, description="Surface element size in m.")


class SimulationSpecModel(Frozen):
    """A forward simulation: stack, pulse, losses, sampling and model."""

    laminate: LaminateModel = Field(description="Layer stack.")
    excitation: ExcitationModel = Field(default_factory=ExcitationModel)
    boundary: BoundaryModel = Field(default_factory=BoundaryModel)
    sampling: SamplingModel = Field(default_factory=SamplingModel)
    model: Literal["quadrupole", "fe1d", "fe3d"] = Field(
        default="quadrupole",
        description="'quadrupole' (exact 1-D, linearised radiation), "
        "'fe1d' (1-D FE, nonlinear radiation), 'fe3d' (3-D FE on a patch).",
    )
    radiation: Literal["nonlinear", "linear"] = Field(
        default="nonlinear", description="Radiation treatment of the FE models."
    )
    patch: PatchModel | None = Field(default=None, description="fe3d patch; default flat.")


class ThermogramSummaryModel(Frozen):
    """What a simulation produced (the curve itself is in the written file)."""

    model: str = Field(description="Model that ran.")
    n_frames: int = Field(description="Number of frames.")
    n_points: int = Field(description="Surface points per frame (1 for the 1-D models).")
    frame_rate_hz: float = Field(description="Frame rate in Hz.")
    cold_frames: int = Field(description="Frames before the pulse.")
    pulse_start_s: float = Field(description="Trigger time in s from the first frame.")
    pulse_s: float = Field(description="Trigger duration in s.")
    ambient_k: float = Field(description="Ambient temperature in K.")
    absorbed_flux_w_m2: float = Field(description="Steady absorbed flux at the centre, W/m^2.")
    peak_rise_k: float = Field(description="Largest front-face rise above ambient in K.")
    peak_time_s: float = Field(description="Time of the peak in s from the first frame.")
    final_rise_k: float = Field(description="Rise at the last frame in K.")
    wall_time_s: float = Field(description="Solver wall time in s.")
    n_dofs: int | None = Field(default=None, description="Unknowns of the FE models.")
