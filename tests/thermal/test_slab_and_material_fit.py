"""thermal.slab against independent oracles, and thermal.material_fit recovering known parameters.

Oracles: the adiabatic slab's cosine series (thermal.thickness.adiabatic_slab_forward) and the
multilayer quadrupole model (thermal.quadrupole.front_face_rise: its own layer matrices and
loss terms) on a one-layer laminate with linear losses.
"""

from __future__ import annotations

import numpy as np
import pytest

from thermal.boundary import Boundary
from thermal.errors import AnalysisError
from thermal.excitation import Excitation
from thermal.heating import Heating
from thermal.laminate import Laminate, Layer
from thermal.material_fit import SlabParameters, fit_slab, slab_misfit
from thermal.quadrupole import front_face_rise
from thermal.slab import reference_forward, slab_response
from thermal.thickness import adiabatic_slab_forward

K, RHO, CP = 0.5, 1500.0, 1000.0
ALPHA = K / (RHO * CP)
L = 2e-3
TAU = L**2 / ALPHA


def test_adiabatic_pulse_matches_the_cosine_series() -> None:
    t = np.linspace(0.0, 3 * TAU, 700)
    ours = slab_response(t, TAU, Heating("pulse", 0.0, 0.5))
    series = adiabatic_slab_forward(ALPHA, 0.5)(L, t)
    assert np.abs(ours - series).max() < 1e-9 * series.max()


@pytest.mark.parametrize("kind", ["pulse", "step"])
def test_losses_and_lag_match_the_quadrupole_model(kind: str) -> None:
    h = 25.0  # W/(m^2 K) on both faces: Bi = h L / k = 0.1
    lam = Laminate((Layer(L, K, RHO, CP),))
    boundary = Boundary(h_front_w_m2k=h, h_back_w_m2k=h, emissivity=0.0)
    pulse = 2.0 if kind == "pulse" else 1e6
    exc = Excitation(power_w=100.0, pulse_s=pulse, lag_s=0.4, enforce_bounds=False)
    t = np.linspace(0.05, 4 * TAU, 400)
    oracle = front_face_rise(lam, exc, boundary, t)
    heating = Heating(kind, 0.0, 2.0 if kind == "pulse" else None, lag_s=0.4)
    ours = slab_response(t, TAU, heating, biot=h * L / K)
    scale = oracle @ ours / (ours @ ours)  # units differ (per energy / per flux)
    assert np.abs(scale * ours - oracle).max() < 1e-8 * oracle.max()


def test_reference_forward_is_exact_for_slabs_under_the_same_flux() -> None:
    t = np.arange(400) * 0.25
    heating = Heating("step", 0.0, None, lag_s=1.5)  # a lamp that warms up
    reference = slab_response(t, 5e-3**2 / ALPHA, heating)
    fwd = reference_forward(t, reference, ALPHA, 5e-3)
    np.testing.assert_allclose(fwd(5e-3, t), reference, atol=1e-9 * reference.max())
    # slab_response is in units of q tau / (rho c L) = q L / k: in the reference's units
    wall = slab_response(t, 1.5e-3**2 / ALPHA, heating) * 5e-3 / 1.5e-3
    # discrete convolution of the sampled input: exact up to its piecewise-constant steps
    assert np.abs(fwd(1.5e-3, t) - wall).max() < 0.01 * wall.max()
    with pytest.raises(AnalysisError, match="one window"):
        fwd(1e-3, t[:-1])


def test_fit_recovers_diffusion_time_losses_and_lag() -> None:
    t = np.linspace(0.02, 2 * TAU, 600)
    heating = Heating("pulse", 0.0, 0.3)
    truth = SlabParameters(TAU, biot=0.08, lag_s=0.25)
    curve = 3.0 * slab_response(t, TAU, Heating("pulse", 0.0, 0.3, lag_s=0.25), biot=0.08)
    noisy = curve + np.random.default_rng(1).normal(0.0, 0.002, t.size)
    fit = fit_slab(
        t,
        noisy,
        heating,
        SlabParameters(TAU / 2, 1e-3, 0.05),
        free=("diffusion_time_s", "biot", "lag_s"),
    )
    p = fit.parameters
    assert p.diffusion_time_s == pytest.approx(truth.diffusion_time_s, rel=0.01)
    assert p.biot == pytest.approx(truth.biot, rel=0.05)
    assert p.lag_s == pytest.approx(truth.lag_s, rel=0.05)
    assert fit.amplitude == pytest.approx(3.0, rel=0.01) and fit.misfit < 0.01


def test_misfit_is_pure_and_the_minimiser_is_injected() -> None:
    t = np.linspace(0.02, 2 * TAU, 200)
    heating = Heating("flash")
    curve = slab_response(t, TAU, heating)
    fixed = SlabParameters(TAU)
    at_truth = slab_misfit(np.array([TAU]), ("diffusion_time_s",), fixed, t, curve, heating)
    assert np.abs(at_truth).max() < 1e-12  # the amplitude is solved inside: scale-free
    again = slab_misfit(np.array([TAU]), ("diffusion_time_s",), fixed, t, 7.0 * curve, heating)
    np.testing.assert_allclose(again, at_truth, atol=1e-12)
    calls: list[np.ndarray] = []

    def grid_search(residual, x0, lower, upper):  # type: ignore[no-untyped-def]
        xs = np.linspace(lower[0], upper[0], 2001)
        costs = [float(np.sum(residual(np.array([x])) ** 2)) for x in xs]
        calls.append(x0)
        return np.array([xs[int(np.argmin(costs))]])

    fit = fit_slab(
        t, curve, heating, SlabParameters(TAU * 3), free=("diffusion_time_s",), minimize=grid_search
    )
    assert len(calls) == 1 and fit.parameters.diffusion_time_s == pytest.approx(TAU, rel=0.01)
    with pytest.raises(AnalysisError, match="among"):
        fit_slab(t, curve, heating, fixed, free=("thickness",))
