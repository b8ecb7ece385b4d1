"""The demo's excitation design: FEMU (``thermal.femu``) per Table 2 tube, lit as the twin
lights it, each candidate scored robustly, and the one sequence the whole inspection records with.

For each Table 2 location the design model is the 1-D laminate of that wall under the flux the
twin's lamp puts on it from the pose that records it (``service.virtual.twin.flux``: distance, beam
shape, incidence, absorbed fraction, lag) seen through its directional emissivity, with the
twin's losses and its noise per binned pixel. FEMU finds short sequences (lamp power, pulse,
frame rate, cooling record within Table 1, the power at most the lamp's) resolving that wall;
its optima and Pareto points, a ladder of pulse x cooling (``LADDER_*``) and the paper's
protocol are the candidates. Each candidate is
then scored (``thermal.femu.design_robust``) on records from forward models that differ from
the analysis model (paint +-20 um, lamp lag +-0.1 s, h +-50 %, the weak and strong light of the
twin's footprint over the wall), ``ROBUST_DRAWS`` noise draws each:

- walls up to ``ROBUST_MAX_WALL_M`` (the 2.05-2.64 mm Table 2 walls): the 95th percentile of
  |error| over every mismatch and draw within the 0.1 mm tolerance;
- thicker walls (the 3.6 and 4.05 mm tubes, whose diffusion time is a whole record): the 95th
  percentile over the draws on the nominal model within the tolerance (under the mismatches
  they miss it on every candidate, 0.13-0.5 mm, so the issue's robust target is the thin walls);
- delaminations at the first two ply interfaces of the thinnest wall, read from
  ``DELAMINATION_PIXELS`` pixels at the weakest light any Table 2 location gets (the 10th
  percentile of the weakest): depth within 20 % in at least ``MIN_PASS_RATE`` of the draws
  (nominal model; the rate under the mismatches is reported beside it).

The robot dwells one sequence at every view, so the shortest candidate passing all three is
chosen; when none does, the one with the smallest worst robust wall figure, flagged. The
analysis of the design (and of the demo's records) is the model method with the window from
the pulse start (``DESIGN_ANALYSIS``). The FEMU runs are cached on disk by their SPEC
(``cache_dir``): a re-run of the demo spends no FE run on a tube it has designed.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from pathlib import Path

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.kinds.femu import FemuResultModel, FemuSpecModel
from api_schemas.lamp import PAPER_PROTOCOL, TABLE1_BOUNDS
from api_schemas.motion import DwellModel
from api_schemas.thermal import ExcitationModel, SamplingModel
from api_schemas.twin import TwinOptionsModel
from planning.pipeline import InspectionPlan
from planning.timing import time_parameterise
from service.virtual.twin.flux import WallFlux
from thermal.boundary import Boundary
from thermal.femu import RobustScore, RobustTarget, robust_score, run_femu
from thermal.laminate import paper_cfrp

__all__ = [
    "DESIGN_ANALYSIS",
    "DESIGN_BOUNDS",
    "PAPER_DWELL",
    "DesignedSequence",
    "RobustCheck",
    "TubeDesign",
    "design_sequence",
    "paper_design",
    "retimed",
]

# The paper's protocol as the motion stage dwells it (api_schemas.lamp.PAPER_PROTOCOL).
PAPER_DWELL = DwellModel()
_COLD_S = PAPER_PROTOCOL.cold_s  # the paper's 40 frames at 40 Hz, kept as a time at any rate
# Table 1 bounds (power, pulse, frame rate) and the cooling record between a short one and
# beyond the paper's (the 4 mm walls need more than its 20 s to resolve).
DESIGN_BOUNDS: dict[str, tuple[float, float]] = {
    "power_w": TABLE1_BOUNDS.power_w,
    "pulse_s": TABLE1_BOUNDS.pulse_s,
    # Table 1 allows 50 Hz; above 25 Hz the 0.5 mm plies' ~0.5 s diffusion time is already
    # sampled 10 times, and the frames only cost FE time (the pipeline is linear in them)
    "frame_rate_hz": (TABLE1_BOUNDS.frame_rate_hz[0], 25.0),
    "cooling_s": (5.0, 40.0),
}
# --quick (tests): two parameters at the quick twin's 10 Hz and the lamp's full power (the
# twin's walls are signal-limited, every 4-D design chose ~500 W): a 5-run start instead of 17,
# on records of a fifth of the frames.
QUICK_BOUNDS: dict[str, tuple[float, float]] = {
    "pulse_s": TABLE1_BOUNDS.pulse_s,
    "cooling_s": (5.0, 30.0),
}
QUICK_FRAME_RATE_HZ = 10.0
# The window from the pulse start (held extension): against the cooling window it keeps the
# heating, so a lag or loss mismatch shifts the phase less (on the 2.05-2.64 mm walls at
# 5 s + 8 s, 10 Hz: worst 95th percentile 0.088-0.097 mm against 0.087-0.103 mm, and at
# 5 s + 12 s 0.10-0.11 against 0.10-0.13 mm).
DESIGN_ANALYSIS = AnalysisOptionsModel(window="from_pulse_start")
ROBUST_DRAWS = 20  # noise draws per forward model (issue 22: >= 20)
ROBUST_MAX_WALL_M = 3.0e-3  # walls held to the tolerance under every mismatch
# pixels a reading is the median of: fewer than a Table 2 location maps (tens), so the noise
# part of the figure is on the safe side; the mismatches dominate it anyway
WALL_PIXELS = 8
DELAMINATION_PIXELS = 4  # a 2 x 2 group: twice the smallest call (MIN_CALL_PIXELS)
DEPTH_TOLERANCE = 0.2  # the depth target
MIN_PASS_RATE = 0.9
MAX_CHECKS = 12  # candidates scored at most (each is one analysis of every record)
# Beside FEMU's candidates (optimal on the nominal model, so short), a ladder of pulse x
# cooling at the lamp's power: the robust optimum lies where lag (short pulses) and losses
# (long records) mismatch least, which the nominal objective cannot see.
LADDER_PULSE_S = (3.0, 5.0, 8.0)
LADDER_COOLING_S = (5.0, 8.0, 12.0)


@dataclass(frozen=True)
class TubeDesign:
    """One Table 2 wall: how the twin lights it, and its FEMU optimum."""

    flux: WallFlux
    nominal_m: float
    femu: FemuResultModel
    cached: bool

    @property
    def chosen(self) -> dict[str, float]:
        assert self.femu.design is not None  # design mode always reports its chosen design
        return self.femu.design.chosen


@dataclass(frozen=True)
class RobustCheck:
    """A candidate sequence run on every wall and delamination under the mismatches.

    walls: the tubes held to the tolerance under every mismatch; thick: those held on the
    nominal model; delaminations: the depth targets' names (mm, "0.60").
    """

    source: str
    score: RobustScore
    walls: tuple[str, ...]
    thick: tuple[str, ...]
    delaminations: tuple[str, ...]

    @property
    def design(self) -> dict[str, float]:
        return self.score.design

    @property
    def time_per_view_s(self) -> float:
        return self.score.time_per_view_s

    @property
    def wall_p95_m(self) -> dict[str, float]:
        """The figure each wall is held to: robust p95 (thin walls), nominal p95 (thick)."""
        p95, nom = self.score.p95, self.score.nominal_p95
        return {**{w: p95[w] for w in self.walls}, **{w: nom[w] for w in self.thick}}

    @property
    def worst_wall_m(self) -> float:
        return max(self.wall_p95_m.values(), default=0.0)

    @property
    def delamination_pass_rate(self) -> dict[str, float]:
        rate = self.score.nominal_pass_rate
        return {d: rate[d] for d in self.delaminations}

    def passes(self, tolerance_m: float) -> bool:
        walls = self.worst_wall_m < tolerance_m
        return walls and min(self.delamination_pass_rate.values(), default=1.0) >= MIN_PASS_RATE


@dataclass(frozen=True)
class DesignedSequence:
    """The chosen sequence as the motion stage (dwell), the twin (excitation, sampling) and the
    analysis take it, the per-tube FEMU runs and the robust checks that chose it."""

    dwell: DwellModel
    excitation: ExcitationModel
    sampling: SamplingModel
    analysis: AnalysisOptionsModel
    tubes: tuple[TubeDesign, ...]
    checks: tuple[RobustCheck, ...]
    chosen: RobustCheck
    within_tolerance: bool

    @property
    def time_per_view_s(self) -> float:
        return self.dwell.cold_frames_s + self.dwell.pulse_s + self.dwell.cooling_s

    @property
    def fe_calls(self) -> int:
        """FE runs spent by the per-tube designs (cached ones count 0)."""
        return sum(0 if t.cached else t.femu.fe_calls for t in self.tubes)


def paper_design(quick: bool = False) -> dict[str, float]:
    """The paper's protocol as a design (--quick: at the quick twin's 10 Hz)."""
    p = PAPER_PROTOCOL
    rate = QUICK_FRAME_RATE_HZ if quick else p.frame_rate_hz
    return {
        "power_w": p.power_w,
        "pulse_s": p.pulse_s,
        "frame_rate_hz": rate,
        "cooling_s": p.cooling_s,
    }


def _parameters(twin: TwinOptionsModel, quick: bool) -> dict[str, list[float]]:
    """The design box: Table 1 with the power at most the lamp's (fixed at it if below)."""
    if quick:
        return {k: list(v) for k, v in QUICK_BOUNDS.items()}
    out = {k: list(v) for k, v in DESIGN_BOUNDS.items()}
    lamp_w = twin.excitation.power_w
    if lamp_w <= out["power_w"][0]:
        del out["power_w"]
    else:
        out["power_w"][1] = min(out["power_w"][1], lamp_w)
    return out


def _spec(
    walls_m: list[float],
    fluxes: list[WallFlux],
    twin: TwinOptionsModel,
    budget: int,
    seed: int,
    quick: bool,
) -> FemuSpecModel:
    exc = twin.excitation
    rate = QUICK_FRAME_RATE_HZ if quick else PAPER_PROTOCOL.frame_rate_hz
    record = PAPER_PROTOCOL.pulse_s + PAPER_PROTOCOL.cooling_s
    return FemuSpecModel.model_validate(
        {
            "laminate": {"preset": "paper_cfrp", "thickness_m": walls_m[0]},
            "model": "quadrupole",
            "excitation": {
                "power_w": min(exc.power_w, PAPER_PROTOCOL.power_w),
                "lag_s": exc.lag_s,
                "absorbed_fraction": exc.absorbed_fraction,
                "enforce_bounds": False,
            },
            "boundary": twin.boundary.model_dump(),
            # the fixed parameters' values and 1 s of cold frames
            "sampling": {
                "frame_rate_hz": rate,
                "duration_s": record,
                "cold_frames": round(_COLD_S * rate),
            },
            "mode": "design",
            "parameters": _parameters(twin, quick),
            "target_thickness_m": walls_m,
            "absorbed_flux_per_watt_w_m2": [f.apparent_per_watt_w_m2 for f in fluxes],
            # the twin's noise per binned pixel, the pipeline the demo's records go through
            "netd_k": twin.binned_netd_k,
            "analysis": DESIGN_ANALYSIS.model_dump(),
            "budget": budget,
            "seed": seed,
        }
    )


def _cached_femu(
    spec: FemuSpecModel, cache_dir: Path | None, executor: Executor | None
) -> tuple[FemuResultModel, bool]:
    """run_femu(spec), or its stored result when the same SPEC ran before (bit-identical:
    the run is deterministic in its SPEC, on any executor)."""
    if cache_dir is None:
        return run_femu(spec, executor=executor), False
    key = hashlib.sha256(spec.model_dump_json().encode()).hexdigest()[:24]
    path = cache_dir / f"femu-{key}.json"
    if path.exists():  # Python's JSON keeps NaN (an unresolved run's thickness); pydantic's not
        return FemuResultModel.model_validate(json.loads(path.read_text())), True
    result = run_femu(spec, executor=executor)
    cache_dir.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result.model_dump(mode="python")))
    return result, False


def delamination_depths_m(thinnest_wall_m: float) -> tuple[float, float]:
    """The first two ply interfaces (m) of the paper laminate of the thinnest Table 2 wall."""
    lam = paper_cfrp(thinnest_wall_m)
    depths = [lam.layers[0].thickness_m]
    for layer in lam.layers[1:3]:
        depths.append(depths[-1] + layer.thickness_m)
    return depths[1], depths[2]


def _targets(tubes: list[TubeDesign]) -> tuple[list[RobustTarget], RobustCheck]:
    """The robust targets (walls, delaminations) and an empty check naming their roles."""
    targets: list[RobustTarget] = []
    walls: list[str] = []
    thick: list[str] = []
    for t in tubes:
        f = t.flux
        robust = t.nominal_m <= ROBUST_MAX_WALL_M
        (walls if robust else thick).append(f.tube)
        targets.append(
            RobustTarget(
                f.tube,
                t.nominal_m,
                f.apparent_per_watt_w_m2,
                f.apparent_range,
                WALL_PIXELS,
                mismatched=robust,
            )
        )
    # the weakest light a Table 2 location gets: the 10th percentile of the weakest lit
    weak = min(t.flux.apparent_per_watt_w_m2 * t.flux.apparent_range[0] for t in tubes)
    names = []
    for depth in delamination_depths_m(min(t.nominal_m for t in tubes)):
        names.append(f"{depth * 1e3:.2f}")
        targets.append(RobustTarget(names[-1], depth, weak, (1.0, 1.0), DELAMINATION_PIXELS, True))
    roles = RobustCheck("", _EMPTY, tuple(walls), tuple(thick), tuple(names))
    return targets, roles


_EMPTY = RobustScore({}, 0.0, {}, {}, {}, {}, 0.0)


def _candidates(
    tubes: list[TubeDesign], quick: bool, power_w: float
) -> list[tuple[str, dict[str, float]]]:
    """Every tube's optimum and Pareto points, the ladder (at ``power_w`` and the first tube's
    frame rate) and the paper's protocol, by time per view."""
    out: dict[tuple[float, ...], tuple[str, dict[str, float]]] = {}
    for t in tubes:
        design = t.femu.design
        assert design is not None
        base = dict(t.chosen)
        points = [(f"{t.flux.tube} optimum", base)]
        points += [(f"{t.flux.tube} Pareto", {**base, **p.inputs}) for p in design.pareto]
        for source, d in points:
            out.setdefault(tuple(round(d[k], 2) for k in sorted(d)), (source, d))
    first = tubes[0].chosen
    for pulse in LADDER_PULSE_S:
        for cooling in LADDER_COOLING_S:
            d = {**first, "pulse_s": pulse, "cooling_s": cooling, "power_w": power_w}
            out.setdefault(tuple(round(d[k], 2) for k in sorted(d)), ("ladder", d))
    paper = paper_design(quick)
    out.setdefault(tuple(round(paper[k], 2) for k in sorted(paper)), ("paper's protocol", paper))
    return sorted(out.values(), key=lambda c: _COLD_S + c[1]["pulse_s"] + c[1]["cooling_s"])


def _robust_choice(
    tubes: list[TubeDesign], twin: TwinOptionsModel, seed: int, quick: bool, tolerance_m: float
) -> tuple[list[RobustCheck], RobustCheck, bool]:
    """The shortest candidate passing the robust checks (module docstring); (the checks run,
    the chosen one, whether it passes)."""
    targets, roles = _targets(tubes)
    b = twin.boundary
    boundary = Boundary(
        h_front_w_m2k=b.h_w_m2k,
        h_back_w_m2k=b.h_w_m2k if b.h_back_w_m2k is None else b.h_back_w_m2k,
        emissivity=b.emissivity,
        ambient_k=b.ambient_k,
    )
    checks: list[RobustCheck] = []
    power = min(twin.excitation.power_w, DESIGN_BOUNDS["power_w"][1])
    for source, design in _candidates(tubes, quick, power)[:MAX_CHECKS]:
        score = robust_score(
            design,
            targets,
            netd_k=twin.binned_netd_k,
            draws=ROBUST_DRAWS,
            seed=seed,
            cold_s=_COLD_S,
            lag_s=twin.excitation.lag_s,
            boundary=boundary,
            tolerance_m=tolerance_m,
            depth_tolerance=DEPTH_TOLERANCE,
            analysis=DESIGN_ANALYSIS,
        )
        checks.append(replace(roles, source=source, score=score))
        if checks[-1].passes(tolerance_m):
            return checks, checks[-1], True
    return checks, min(checks, key=lambda c: c.worst_wall_m), False


def design_sequence(
    nominal_walls_m: dict[str, float],
    fluxes: tuple[WallFlux, ...],
    twin: TwinOptionsModel,
    budget: int,
    seed: int = 0,
    *,
    quick: bool = False,
    cache_dir: Path | None = None,
    executor: Executor | None = None,
    progress: Callable[[float, str], None] | None = None,
) -> DesignedSequence:
    """FEMU per Table 2 wall under the twin's lighting, then the shortest robust sequence.

    Parameters
    ----------
    nominal_walls_m : tube -> nominal wall in m (the tubes of ``fluxes``).
    fluxes : how the twin lights each location (``service.virtual.twin.flux.table2_fluxes``); a
        location no pose sees is left out of the design.
    twin : the twin's options (lamp, losses, noise per binned pixel) the design model copies.
    budget : FE runs per tube's FEMU run.
    quick : design pulse and cooling only (``QUICK_BOUNDS``), for tests.
    cache_dir : where FEMU results are kept by SPEC (None: no cache).
    executor : runs each FEMU run's FE batches (None: in this process).
    """
    report = progress or (lambda fraction, message: None)
    seen = [f for f in fluxes if f.pose_index >= 0]
    tubes: list[TubeDesign] = []
    for k, f in enumerate(seen):
        report(k / (len(seen) + 1), f"FEMU for the {f.tube} wall")
        spec = _spec([nominal_walls_m[f.tube]], [f], twin, budget, seed, quick)
        result, cached = _cached_femu(spec, cache_dir, executor)
        tubes.append(TubeDesign(f, nominal_walls_m[f.tube], result, cached))
    report(len(seen) / (len(seen) + 1), "robust checks of the candidates on every wall")
    tolerance = FemuSpecModel.model_fields["tolerance_m"].default
    checks, chosen, ok = _robust_choice(tubes, twin, seed, quick, tolerance)
    d = chosen.design
    rate = float(d["frame_rate_hz"])
    cold = max(2, round(_COLD_S * rate))  # as the robust records had them
    return DesignedSequence(
        dwell=DwellModel(cold_frames_s=cold / rate, pulse_s=d["pulse_s"], cooling_s=d["cooling_s"]),
        excitation=twin.excitation.model_copy(
            update={"power_w": d["power_w"], "pulse_s": d["pulse_s"]}
        ),
        sampling=SamplingModel(
            frame_rate_hz=rate, duration_s=d["pulse_s"] + d["cooling_s"], cold_frames=cold
        ),
        analysis=DESIGN_ANALYSIS.model_copy(update={"cold_frames": cold}),
        tubes=tuple(tubes),
        checks=tuple(checks),
        chosen=chosen,
        within_tolerance=ok,
    )


def retimed(plan: InspectionPlan, dwell: DwellModel) -> InspectionPlan:
    """The plan with its trajectory re-timed for another dwell (the same legs and order:
    the sequence and the paths do not depend on the dwell, only the timing does)."""
    motion = plan.motion
    options = motion.options.model_copy(update={"dwell": dwell})
    trajectory = time_parameterise(
        [leg.path for leg in motion.legs],
        plan.cell.robot.limits,
        cell=plan.cell,
        dwell=dwell,
        options=options.timing,
    )
    return replace(plan, motion=replace(motion, trajectory=trajectory, options=options))
