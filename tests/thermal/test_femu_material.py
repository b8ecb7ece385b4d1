"""Material updating: a known diffusivity from a thermogram of another model, plus noise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from api_schemas.thermal import LaminateModel, SimulationSpecModel
from thermal.boundary import Boundary
from thermal.errors import ThermalError
from thermal.excitation import Excitation
from thermal.femu.ars import ARSCall
from thermal.femu.material import (
    MaterialObjective,
    fit_material,
    measured_curve,
    structural_diffusivity,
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
    r = fit_material(objective, ARSCall(BOUNDS, budget=40, seed=0))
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


def test_with_a_uniform_incident_flux_the_absorbed_fraction_scales_it() -> None:
    """The demo's reference: the incident flux is known (the lamp), the fraction is fitted."""
    spec = SPEC.model_copy(
        update={
            "excitation": SPEC.excitation.model_copy(
                update={"absorbed_flux_w_m2": 800.0, "absorbed_fraction": 1.0}
            )
        }
    )
    objective = MaterialObjective(spec, NAMES, _measured().measured)
    full = objective.model_rise(objective.values(np.array([4e-7, 1.0, 10.0])))
    part = objective.model_rise(objective.values(np.array([4e-7, 0.6, 10.0])))
    np.testing.assert_allclose(part, 0.6 * full, rtol=1e-10)
    # and the rise is that of 800 W/m^2 absorbed: the adiabatic end state of the 5 s pulse
    lam = with_diffusivity(Laminate.from_schema(spec.laminate), 4e-7)
    adiabatic = MaterialObjective(
        spec.model_copy(
            update={
                "boundary": spec.boundary.model_copy(update={"h_w_m2k": 0.0, "emissivity": 0.0})
            }
        ),
        NAMES,
        dataclasses.replace(
            objective.measured, times_s=np.array([objective.measured.pulse_start_s + 400.0])
        ),
    )
    end = adiabatic.model_rise(adiabatic.values(np.array([4e-7, 1.0, 0.0])))
    assert end[0] == pytest.approx(800.0 * 5.0 / lam.heat_capacity_per_area_j_m2k, rel=1e-3)


def test_the_laminate_takes_a_fitted_effective_diffusivity() -> None:
    """The processing's paper laminate with a fitted diffusivity: the effective (series)
    diffusivity is the one asked for, the paint and every rho c kept, the plies scaled alike."""
    lam = paper_cfrp(2.64e-3)
    target = 0.8 * lam.diffusivity_through_m2s
    got = lam.with_through_diffusivity(target)
    assert got.diffusivity_through_m2s == pytest.approx(target, rel=1e-12)
    assert got.layers[0] == lam.layers[0] and got.layers[0].coating
    ratios = [
        b.k_through_w_mk / a.k_through_w_mk for a, b in zip(lam.layers, got.layers, strict=True)
    ]
    assert len({round(r, 12) for r in ratios[1:]}) == 1 and ratios[1] < 1.0
    assert [la.volumetric_heat_j_m3k for la in got.layers] == [
        la.volumetric_heat_j_m3k for la in lam.layers
    ]
    with pytest.raises(ThermalError, match="diffusivity_m2s"):
        lam.with_through_diffusivity(1.0)  # more than the paint alone lets through


def test_the_processing_with_the_fitted_diffusivity_gets_the_wall_back() -> None:
    """A laminate of slower plies: the paper laminate's default reads it thick; given the
    plies' diffusivity (as the demo's material updating hands it on) it reads it right."""
    from api_schemas.analysis import AnalysisOptionsModel
    from thermal.femu.objective import pipeline_thickness

    wall, slow = 2.64e-3, 0.8 * structural_diffusivity(paper_cfrp())
    spec = SPEC.model_copy(update={"model": "quadrupole"})
    tg = simulate_spec(spec, laminate=with_diffusivity(paper_cfrp(wall), slow))
    noisy = add_camera_noise(tg, CameraNoise(netd_k=0.01, pixels=4, seed=1))
    base = AnalysisOptionsModel(method="model", cold_frames=spec.sampling.cold_frames)
    default = pipeline_thickness(noisy, base)
    fitted = pipeline_thickness(
        noisy,
        base.model_copy(
            update={
                "model": "quadrupole_paper_cfrp",
                "diffusivity_m2s": with_diffusivity(paper_cfrp(), slow).diffusivity_through_m2s,
            }
        ),
    )
    assert default > 1.05 * wall  # ~ 1/sqrt(0.8): the wrong material reads the wall thick
    assert fitted == pytest.approx(wall, rel=0.01)
