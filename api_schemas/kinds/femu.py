"""``femu`` job kind and ``thermoplan femu`` SPEC: excitation design and material updating.

SI units throughout; the unit of each field is in its name and description.
"""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase
from api_schemas.rules import all_of, relation_error
from api_schemas.thermal import SimulationSpecModel

__all__ = [
    "DESIGN_PARAMETER_NAMES",
    "MATERIAL_PARAMETER_NAMES",
    "REQUEST",
    "RESULT",
    "FemuDesignModel",
    "FemuIllPosednessModel",
    "FemuJobRequest",
    "FemuLossModel",
    "FemuMaterialModel",
    "FemuParetoPointModel",
    "FemuResultModel",
    "FemuRunModel",
    "FemuSpecModel",
    "FemuVoteClusterModel",
    "FemuVoteModel",
]

DESIGN_PARAMETER_NAMES = ("power_w", "pulse_s", "frame_rate_hz", "cooling_s")
MATERIAL_PARAMETER_NAMES = ("diffusivity_m2s", "absorbed_fraction", "h_w_m2k")
# Every name either mode takes, as the schema's enum of the parameters' keys (which mode
# takes which is a cross-field rule: the description states it, the validator checks it).
ParameterName = Literal[
    "power_w", "pulse_s", "frame_rate_hz", "cooling_s",
    "diffusivity_m2s", "absorbed_fraction", "h_w_m2k",
]  # fmt: skip


_POSITIVE = {"type": "number", "exclusiveMinimum": 0}
_POSITIVES = {"anyOf": [_POSITIVE, {"type": "array", "items": _POSITIVE, "minItems": 1}]}
# Which mode takes which parameters and what design needs (the validator's rules, for the
# schema); that each parameter's low < high and that the fluxes pair up with the targets
# relate values to each other, which JSON Schema cannot state (descriptions say them).
_MODE_RULES = {
    "if": {"required": ["mode"], "properties": {"mode": {"const": "design"}}},
    "then": {
        "required": ["target_thickness_m"],
        "properties": {
            "parameters": {"propertyNames": {"enum": list(DESIGN_PARAMETER_NAMES)}},
            "solver": {"not": {"const": "least_squares"}},
            "target_thickness_m": _POSITIVES,
            "absorbed_flux_per_watt_w_m2": {"anyOf": [{"type": "null"}, _POSITIVES]},
        },
    },
    "else": {
        "properties": {"parameters": {"propertyNames": {"enum": list(MATERIAL_PARAMETER_NAMES)}}}
    },
}


class FemuSpecModel(SimulationSpecModel):
    """A FEMU problem: the simulation around it plus what to optimise and how hard."""

    model_config = ConfigDict(json_schema_extra=all_of(_MODE_RULES))

    mode: Literal["design", "material"] = Field(
        description="'design': lamp power, pulse, frame rate (and cooling) so that the pipeline's "
        "thickness matches target_thickness_m; 'material': fit the laminate to 'measured'."
    )
    parameters: dict[ParameterName, tuple[float, float]] = Field(
        min_length=1,
        description="Parameter name -> [low, high] (SI), low < high. Design takes only "
        "power_w (W), pulse_s (s), frame_rate_hz (Hz), cooling_s (s, record after the pulse); "
        "material only diffusivity_m2s (m^2/s, structural layers), absorbed_fraction (-), "
        "h_w_m2k (W/(m^2 K)).",
    )
    target_thickness_m: float | list[float] | None = Field(
        default=None,
        description="Design: expected wall thickness in m (paint included), one measurement "
        "point per SPEC; a list shares one design among several points (RMS of their errors).",
    )
    absorbed_flux_per_watt_w_m2: float | list[float] | None = Field(
        default=None,
        description="Design: absorbed flux at each target's point per electrical watt of lamp "
        "power, W/m^2 per W (one value, or one per target_thickness_m); how the cell's lamp "
        "lights that point from its pose (incidence, distance, emissivity). Default: the "
        "excitation's own footprint at its centre.",
    )
    measured: str | None = Field(
        default=None,
        description="Material (CLI): path of the measured thermogram of an area of the "
        "laminate's known thickness; the job takes measured_thermogram_id instead.",
    )
    budget: int = Field(default=60, ge=3, le=5000, description="Largest number of FE runs.")
    solver: Literal["least_squares", "ars"] | None = Field(
        default=None,
        description="Optimiser. Material: 'least_squares' (default; trust-region Gauss-Newton "
        "on the misfit residual from the centre of the bounds, the Jacobian's runs in one "
        "batch) or 'ars' (the black-box adaptive response surface). Design: 'ars' only (the "
        "thickness pipeline is a black box).",
    )
    seed: int = Field(default=0, ge=0, description="Seed of every random choice.")
    multistart: bool = Field(
        default=True,
        description="ARS: multi-start from the design corners and centre (majority vote).",
    )
    analysis: AnalysisOptionsModel = Field(
        default_factory=AnalysisOptionsModel,
        description="Design: thickness pipeline options applied to each simulated record.",
    )
    netd_k: float = Field(
        default=0.05, ge=0, description="Design: camera noise (NETD) in K added to each record."
    )
    noise_pixels: int = Field(
        default=16,
        ge=1,
        le=4096,
        description="Design: pixels of the noisy patch (median thickness).",
    )
    tolerance_m: float = Field(
        default=0.1e-3, gt=0, description="Design: accepted thickness error in m (0.1 mm)."
    )
    max_rise_k: float = Field(
        default=40.0, gt=0, description="Design: resin-safe limit of the peak surface rise, K."
    )
    min_snr: float = Field(default=40.0, ge=0, description="Design: minimum peak rise / NETD.")
    time_weight: float = Field(
        default=3.0,
        ge=0,
        description="Design: weight of the time-per-view term (0: thickness error only). The "
        "term is time_weight * tolerance_m * time / 26 s; 3 lets the search trade a 26 s record "
        "for a short one at the price of up to 3 tolerances of error (bench_femu: about half "
        "the time per view of weight 1 on thin walls); the chosen design stays within tolerance.",
    )

    @model_validator(mode="after")
    def _check_mode(self) -> FemuSpecModel:
        names = DESIGN_PARAMETER_NAMES if self.mode == "design" else MATERIAL_PARAMETER_NAMES
        for name, (low, high) in self.parameters.items():
            if name not in names:
                raise ValueError(
                    f"parameters: {name!r} is not a {self.mode} parameter; allowed: {list(names)}"
                )
            if not low < high:
                raise relation_error(
                    "unordered", f"parameters.{name}: low must be < high; got [{low}, {high}]"
                )
        if self.mode == "design":
            if self.solver == "least_squares":
                raise ValueError(
                    "solver: 'least_squares' needs a residual model (mode='material'); the "
                    "design objective (the thickness pipeline) is a black box: use 'ars'"
                )
            targets = self.target_thickness_m
            if targets is None or (isinstance(targets, list) and not targets):
                raise ValueError("target_thickness_m is required for mode='design'")
            if min(targets if isinstance(targets, list) else [targets]) <= 0:
                raise ValueError("target_thickness_m must be > 0 m")
            flux = self.absorbed_flux_per_watt_w_m2
            if flux is not None:
                n_t = len(targets) if isinstance(targets, list) else 1
                n_f = len(flux) if isinstance(flux, list) else 1
                if n_f == 0 or min(flux if isinstance(flux, list) else [flux]) <= 0:
                    raise ValueError(f"absorbed_flux_per_watt_w_m2: each must be > 0; got {flux}")
                if n_f != n_t:
                    raise relation_error(
                        "length_mismatch",
                        "absorbed_flux_per_watt_w_m2: one value per target_thickness_m "
                        f"({n_t}); got {flux}",
                    )
        return self


class FemuJobRequest(JobRequestBase):
    """`kind = femu`: excitation design or material updating with FE runs on the executor."""

    kind: Literal["femu"]
    spec: FemuSpecModel
    measured_thermogram_id: str | None = Field(
        default=None,
        pattern=r"^[0-9a-f]{64}$",
        description="Material mode: thermogram uploaded with `POST /v1/thermograms`.",
    )


class FemuRunModel(Frozen):
    """One FE run of the history."""

    index: int = Field(description="Position in the history (submission order).")
    batch: int = Field(description="FE batch the run was part of (0 = central-composite start).")
    inputs: dict[str, float] = Field(description="Parameter values, SI.")
    objective: float = Field(description="Objective: norm of the residual (m or K).")
    info: dict[str, float] = Field(description="By-products: thickness found, peak rise, time...")


class FemuVoteClusterModel(Frozen):
    """A minimum the multi-start converged to."""

    inputs: dict[str, float] = Field(description="Parameter values, SI.")
    objective: float
    votes: int = Field(description="Starts that ended here.")


class FemuVoteModel(Frozen):
    """The majority vote of the multi-start."""

    n_starts: int
    majority: bool = Field(description="The best minimum holds more than half of the votes.")
    clusters: list[FemuVoteClusterModel] = Field(description="Minima, best first.")


class FemuIllPosednessModel(Frozen):
    """Is the minimum unique within the bounds, and how flat is it?

    ARS: from the multi-start's clusters and the runs. Least squares (one start, so no
    second minimum is looked for): flatness from the Jacobian, linearised at the optimum.
    """

    tolerance: float = Field(description="Objective tolerance of the check (objective units).")
    unique: bool = Field(description="No distinct second minimum within the tolerance.")
    ill_posed: bool = Field(description="Not unique, or some parameter is flat.")
    flatness: dict[str, float] = Field(
        description="Extent of the near-optimal runs as a fraction of each parameter's range."
    )
    flat_parameters: list[str] = Field(description="Parameters with flatness > 0.2.")
    second_minimum: FemuVoteClusterModel | None = None
    near_optimal_runs: int


class FemuParetoPointModel(Frozen):
    """A non-dominated design: thickness error against inspection time per view."""

    inputs: dict[str, float]
    max_thickness_error_m: float
    time_per_view_s: float


class FemuDesignModel(Frozen):
    """The chosen design: the shortest feasible run within the thickness tolerance."""

    chosen: dict[str, float] = Field(
        description="power_w, pulse_s, frame_rate_hz, cooling_s of the chosen design."
    )
    time_per_view_s: float = Field(description="Cold frames + pulse + cooling, s.")
    paper_time_per_view_s: float = Field(description="The paper's 1 + 5 + 20 s protocol.")
    max_thickness_error_m: float
    within_tolerance: bool
    peak_rise_k: float
    snr: float
    pareto: list[FemuParetoPointModel] = Field(description="Non-dominated runs by time.")


class FemuLossModel(Frozen):
    """The surface losses the material fit assumed (both faces)."""

    h_w_m2k: float = Field(description="Convection coefficient used, W/(m^2 K).")
    h_fitted: bool = Field(description="h was a fitted parameter (else fixed by the SPEC).")
    emissivity: float = Field(description="Emissivity used (fixed by the SPEC's boundary).")
    h_radiation_w_m2k: float = Field(
        description="Radiation linearised about ambient, 4 eps sigma T_inf^3, W/(m^2 K)."
    )
    h_total_w_m2k: float = Field(description="Convection + linearised radiation, W/(m^2 K).")
    description: str = Field(description="The loss model in words.")


class FemuMaterialModel(Frozen):
    """The fitted material, and whether the model reproduces the record."""

    solver: Literal["least_squares", "ars"] = Field(description="Optimiser that ran.")
    rms_misfit_k: float = Field(description="RMS of model - measured rise, K.")
    noise_k: float = Field(
        description="Noise the misfit is compared with, K: the standard deviation of the "
        "record's spatial-mean curve over its cold frames (noise_source 'cold_frames'), or "
        "the SPEC's netd_k / sqrt(pixels) with fewer than 8 cold frames ('netd')."
    )
    noise_source: Literal["cold_frames", "netd"] = Field(description="Where noise_k comes from.")
    misfit_ratio: float = Field(description="rms_misfit_k / noise_k.")
    misfit_flag: bool = Field(
        description="True when rms_misfit_k > 1.5 x noise_k: the model does not reproduce the "
        "record and the fitted values are biased (see misfit_reason)."
    )
    misfit_reason: str = Field(description="The verdict of the misfit check in words.")
    loss_model: FemuLossModel = Field(description="The losses the fit assumed.")
    standard_error: dict[str, float] | None = Field(
        default=None,
        description="Least squares: 1-sigma error of each fitted parameter (SI) from the "
        "Jacobian at the optimum and the residual noise (noise_k); None for ARS.",
    )
    converged: bool | None = Field(
        default=None,
        description="Least squares: a tolerance was met before the budget ran out; None for ARS.",
    )
    laminate_diffusivity_m2s: float = Field(
        description="Effective through-thickness diffusivity of the fitted laminate (paint "
        "included), m^2/s: pass it to `thermoplan analyse --diffusivity-m2s`."
    )


class FemuResultModel(Frozen):
    """Outcome of a FEMU run (result.json of ``thermoplan femu``)."""

    kind: Literal["femu"] = "femu"
    mode: Literal["design", "material"]
    optimum: dict[str, float] = Field(description="Best parameter values, SI.")
    objective: float = Field(description="Objective at the optimum (m for design, K material).")
    fe_calls: int = Field(description="Distinct FE runs made.")
    fe_batches: int = Field(description="Batches sent to the executor.")
    influence: dict[str, float] = Field(
        description="Effect of each parameter on the objective: ARS, the main effect from the "
        "corners; least squares, ||d residual / d parameter|| over its range at the optimum."
    )
    major_parameters: list[str]
    vote: FemuVoteModel
    illposedness: FemuIllPosednessModel
    history: list[FemuRunModel] = Field(description="Every FE run, in submission order.")
    design: FemuDesignModel | None = None
    material: FemuMaterialModel | None = None
    wall_time_s: float = Field(description="Wall time, s.")


REQUEST, RESULT = FemuJobRequest, FemuResultModel
