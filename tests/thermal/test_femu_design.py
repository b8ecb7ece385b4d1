"""Excitation design: a laminate of known thickness, re-checked by an independent simulation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.thermal import LaminateModel, SimulationSpecModel
from thermal.analysis import analyse
from thermal.errors import ThermalError
from thermal.excitation import Excitation
from thermal.femu.ars import ARSCall
from thermal.femu.design import (
    DesignLimits,
    DesignObjective,
    DesignOutcome,
    design_excitation,
    pareto_front,
)
from thermal.laminate import paper_cfrp
from thermal.simulate import Sampling, simulate

SPEC = SimulationSpecModel(laminate=LaminateModel(preset="paper_cfrp"))
NAMES = ("pulse_s", "frame_rate_hz", "cooling_s")
BOUNDS = np.array([[2.0, 20.0], [5.0, 50.0], [3.0, 30.0]])
TARGET = 2.05e-3  # the demo frame's down tube (paper Table 2)


def _independent_thickness(design: dict[str, float], netd: float, pixels: int, seed: int) -> float:
    """Simulate and analyse the chosen design without any FEMU code."""
    fr = design["frame_rate_hz"]
    cold = max(2, round(1.0 * fr))
    tg = simulate(
        paper_cfrp(TARGET),
        Excitation(power_w=design["power_w"], pulse_s=design["pulse_s"]),
        Sampling(fr, design["pulse_s"] + design["cooling_s"], cold),
    )
    rng = np.random.default_rng(seed)
    frames = tg.frames[:, :1, :1] + rng.normal(0.0, netd, (tg.n_frames, 1, pixels))
    res = analyse(dataclasses.replace(tg, frames=frames), AnalysisOptionsModel(cold_frames=cold))
    return float(np.nanmedian(res.thickness.thickness_m))


@pytest.fixture(scope="module")
def known_wall() -> tuple[DesignObjective, DesignOutcome]:
    """The design of the down tube's wall, 45 FE runs: checked for its choice and its front."""
    objective = DesignObjective(SPEC, NAMES, (TARGET,), time_weight=1.0)
    return objective, design_excitation(objective, ARSCall(BOUNDS, budget=45, seed=0))


@pytest.mark.slow
def test_design_of_a_known_wall_meets_the_tolerance(
    known_wall: tuple[DesignObjective, DesignOutcome],
) -> None:
    objective, out = known_wall
    assert out.ars.n_fe <= 45
    assert out.within_tolerance
    design = objective.design(out.chosen.x)
    z = _independent_thickness(design, 0.05, 16, seed=0)
    assert abs(z - TARGET) < 0.1e-3
    assert abs(z - out.chosen.info["thickness_m"]) < 1e-9  # the objective saw the same record
    assert out.chosen.info["time_per_view_s"] == pytest.approx(
        1.0 + design["pulse_s"] + design["cooling_s"]
    )
    # The chosen design is the shortest of the runs within tolerance.
    ok = [r for r in out.ars.runs if r.info["max_thickness_error_m"] <= 0.1e-3]
    assert out.chosen.info["time_per_view_s"] == min(r.info["time_per_view_s"] for r in ok)


@pytest.mark.slow
def test_pareto_front_is_non_dominated_and_sorted_by_time(
    known_wall: tuple[DesignObjective, DesignOutcome],
) -> None:
    # the known wall's 45 runs (this test ran its own 30 before: the same check, fewer runs)
    _, out = known_wall
    front = pareto_front(out.ars.runs, max_points=1000)
    feasible = [r for r in out.ars.runs if r.info["feasible"] == 1.0]
    for p in front:
        for q in feasible:
            dominates = (
                q.info["time_per_view_s"] <= p.info["time_per_view_s"]
                and q.info["max_thickness_error_m"] <= p.info["max_thickness_error_m"]
                and (
                    q.info["time_per_view_s"] < p.info["time_per_view_s"]
                    or q.info["max_thickness_error_m"] < p.info["max_thickness_error_m"]
                )
            )
            assert not dominates
    times = [p.info["time_per_view_s"] for p in front]
    assert times == sorted(times)
    assert len(out.pareto) <= 8


def test_rise_limit_is_a_constraint() -> None:
    limits = DesignLimits(max_rise_k=6.0, min_snr=20.0)
    objective = DesignObjective(SPEC, ("power_w", "pulse_s"), (TARGET,), limits=limits)
    out = design_excitation(objective, ARSCall(np.array([[100.0, 500.0], [2.0, 20.0]]), 25, seed=0))
    assert out.chosen.info["feasible"] == 1.0 and out.chosen.info["peak_rise_k"] <= 6.0
    assert any(r.info["feasible"] == 0.0 for r in out.ars.runs)  # 500 W x 20 s overheats


def test_shared_design_and_bad_names() -> None:
    objective = DesignObjective(
        SPEC, NAMES, (2.05e-3, 2.21e-3), analysis=AnalysisOptionsModel(), time_weight=0.0
    )
    ev = objective(np.array([5.0, 40.0, 20.0]))
    assert ev.residual.shape == (5,)  # two errors, two constraints, one time term
    assert ev.info["max_thickness_error_m"] >= ev.info["thickness_error_m"] * 0.999
    with pytest.raises(ThermalError, match="parameters"):
        DesignObjective(SPEC, ("voltage_v",), (TARGET,))
