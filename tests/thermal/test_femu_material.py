"""Material updating: a known diffusivity from a thermogram of another model, plus noise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from api_schemas.thermal import LaminateModel, SimulationSpecModel
from thermal.boundary import Boundary
from thermal.errors import ThermalError
from thermal.excitation import Excitation
from thermal.femu.material import (
    MaterialObjective,
    fit_material,
    measured_curve,
    thermogram_misfit,
    with_diffusivity,
)
from thermal.femu.objective import CameraNoise, add_camera_noise
from thermal.laminate import Laminate, paper_cfrp
from thermal.simulate import simulate_spec

SPEC = SimulationSpecModel(laminate=LaminateModel(preset="paper_cfrp", thickness_m=2.64e-3))
NAMES = ("diffusivity_m2s", "absorbed_fraction", "h_w_m2k")
BOUNDS = np.array([[2e-7, 8e-7], [0.5, 1.0], [2.0, 30.0]])
TRUTH = (3.9e-7, 0.82, 14.0)


def _measured() -> MaterialObjective:
    """fe1d with nonlinear radiation (the fit uses the linearised quadrupole), 50 mK noise."""
    spec = SPEC.model_copy(update={"model": "fe1d"})
    assert spec.radiation == "nonlinear"
    alpha, af, h = TRUTH
    base_exc = Excitation.from_schema(spec.excitation)
    base_bnd = Boundary.from_schema(spec.boundary)
    tg = simulate_spec(
        spec,
        laminate=with_diffusivity(Laminate.from_schema(spec.laminate), alpha),
        excitation=dataclasses.replace(base_exc, absorbed_fraction=af),
        boundary=dataclasses.replace(base_bnd, h_front_w_m2k=h, h_back_w_m2k=h),
    )
    noisy = add_camera_noise(tg, CameraNoise(netd_k=0.05, pixels=16, seed=3))
    return MaterialObjective(SPEC, NAMES, measured_curve(noisy))


@pytest.mark.slow
def test_recovers_a_known_diffusivity_within_2_percent_in_40_fe_calls() -> None:
    objective = _measured()
    r = fit_material(objective, BOUNDS, budget=40, seed=0)
    assert r.n_fe <= 40
    assert abs(r.x[0] / TRUTH[0] - 1) < 0.02
    assert abs(r.x[1] / TRUTH[1] - 1) < 0.05
    # The misfit is at the noise floor: 50 mK over 16 averaged pixels ~ 12.5 mK.
    assert r.fun < 0.02


def test_misfit_is_the_rms_difference() -> None:
    a = np.array([1.0, 2.0, 3.0, 4.0])
    b = a + np.array([0.1, -0.1, 0.1, -0.1])
    assert np.linalg.norm(thermogram_misfit(a, b)) == pytest.approx(0.1)
    assert np.all(thermogram_misfit(a, a) == 0)


def test_with_diffusivity_keeps_paint_and_heat_capacity() -> None:
    lam = with_diffusivity(paper_cfrp(), 3e-7)
    assert lam.layers[0] == paper_cfrp().layers[0]
    for layer in lam.layers[1:]:
        assert layer.diffusivity_through_m2s == pytest.approx(3e-7)
        assert layer.volumetric_heat_j_m3k == paper_cfrp().layers[1].volumetric_heat_j_m3k


def test_absorbed_fraction_needs_a_footprint() -> None:
    spec = SPEC.model_copy(
        update={"excitation": SPEC.excitation.model_copy(update={"absorbed_flux_w_m2": 2000.0})}
    )
    objective = _measured()
    with pytest.raises(ThermalError, match="absorbed_fraction"):
        MaterialObjective(spec, NAMES, objective.measured)
