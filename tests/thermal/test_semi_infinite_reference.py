"""Depths of a step heated to the end without a nominal thickness (thermal.analysis_reference).

Oracle: every pixel an exact 1-D adiabatic slab, front-face transform ``coth(r) / r`` times
the flux's transform, inverted numerically: a lamp that warms up with a time constant ``c``
and then drifts, ``q(t) = (1 - exp(-t / c)) (1 + b t)``, has ``Q(p) = 1 / p - 1 / (p + 1/c)
+ b (1 / p^2 - 1 / (p + 1/c)^2)``: a route independent of the analysis, which convolves the
sound area's sampled curve with the step response of ``Z_L / Z_ref``.
"""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.analysis import AnalysisOptionsModel
from thermal.analysis import analyse
from thermal.analysis_options import Material
from thermal.analysis_reference import stated_misfit
from thermal.heating import Heating
from thermal.quadrupole import invert_laplace
from thermal.slab import reference_forward, slab_response, slab_transform
from thermal.thermogram import Thermogram

ALPHA = 1.1e-7  # PMMA, m^2/s
RATE = 5.0  # Hz
RECORD_S = 50.0
COLD = 5
SOUND_M = 5e-3  # 227 s diffusion time: the 50 s record never shows its rear wall
PATCHES = ((1e-3, slice(4, 12), slice(4, 12)), (2e-3, slice(4, 12), slice(28, 36)))


def _rise(wall_m: float, t: np.ndarray, lamp_s: float, drift_per_s: float) -> np.ndarray:
    """Front-face rise (units q0 / (rho c)) of an adiabatic wall under the lamp of the module
    docstring (``lamp_s`` 0: a step)."""
    tau = wall_m**2 / ALPHA

    def flux(p: np.ndarray) -> np.ndarray:
        q = 1.0 / p + drift_per_s / p**2
        if lamp_s > 0:
            q = q - 1.0 / (p + 1.0 / lamp_s) - drift_per_s / (p + 1.0 / lamp_s) ** 2
        return np.asarray(q)

    return invert_laplace(lambda p: slab_transform(p, tau) / wall_m * flux(p), t)


def _record(lamp_s: float, drift_per_s: float, noise_k: float = 0.02) -> Thermogram:
    """A 16 x 40 px plate of 5 mm with two 8 x 8 px patches of 1 and 2 mm ligament, every
    pixel 1-D (no lateral flow), heated from 1 s to the end; 20 mK white noise, seeded."""
    n = COLD + round(RECORD_S * RATE)
    times = np.arange(n) / RATE
    start = COLD / RATE
    walls = np.full((16, 40), SOUND_M)
    for wall, rows, cols in PATCHES:
        walls[rows, cols] = wall
    curves = {w: _rise(w, times - start, lamp_s, drift_per_s) for w in np.unique(walls)}
    scale = 30.0 / curves[SOUND_M][-1]  # ~30 K at the end, as the Plexiglas sample
    frames = np.stack([curves[w] for w in walls.ravel()], axis=1).reshape(n, *walls.shape)
    noise = np.random.default_rng(21).normal(0.0, noise_k, frames.shape)
    return Thermogram(295.0 + scale * frames + noise, times, "K", start, None, COLD)


def _patch_depths(thickness_m: np.ndarray) -> list[float]:
    return [float(np.nanmedian(thickness_m[rows, cols])) for _, rows, cols in PATCHES]


def test_semi_infinite_reference_is_the_wall_the_record_cannot_reach() -> None:
    # a wall under a constant step, against the analytic semi-infinite body 2 sqrt(alpha t/pi)
    t = np.arange(250) / RATE
    reference = 2.0 * np.sqrt(ALPHA * t / np.pi)  # units q / k
    fwd = reference_forward(t, reference, ALPHA, None)
    for wall in (1e-3, 2e-3, 3e-3):
        # slab_response's step is in units q / (rho c L): times alpha / L in units q / k
        exact = slab_response(t, wall**2 / ALPHA, Heating("step", 0.0, None)) * ALPHA / wall
        assert np.abs(fwd(wall, t) - exact).max() < 0.01 * exact.max()
    # a reference too thick for the record is the semi-infinite one (rear wall ~1e-3 of it)
    np.testing.assert_allclose(
        reference_forward(t, reference, ALPHA, 50e-3)(2e-3, t), fwd(2e-3, t), rtol=1e-6
    )


def test_stated_step_misfit_separates_a_drifting_lamp() -> None:
    t = np.arange(1, 250) / RATE
    plain = Material("slab", ALPHA).forward(Heating("step", 0.0, None))
    # the stated step describes a slab under a step (table walls are 9 % apart: < 1 %) ...
    assert stated_misfit(t, _rise(SOUND_M, t, 0.0, 0.0), plain, 0.15e-3, 10e-3) < 0.01
    # ... and misses one under a lamp that warms up over 1.5 s by far more than 2 %
    assert stated_misfit(t, _rise(SOUND_M, t, 1.5, 0.01), plain, 0.15e-3, 10e-3) > 0.05
    # a drift alone is no refusal: a thinner wall's rear mimics it (1.6 % for +100 %)
    assert stated_misfit(t, _rise(SOUND_M, t, 0.0, 0.02), plain, 0.15e-3, 10e-3) < 0.02


def test_depths_under_a_drifting_lamp_without_a_nominal() -> None:
    opts = AnalysisOptionsModel(excitation="step", diffusivity_m2s=ALPHA)
    result = analyse(_record(lamp_s=1.5, drift_per_s=0.01), opts)
    assert result.material.model == "slab_relative_to_reference"
    reach = result.material.semi_infinite_reference_m
    assert reach == pytest.approx(np.sqrt(4 * ALPHA * result.sequence.times_s[-1]))
    depths = _patch_depths(result.thickness.thickness_m)
    assert depths == pytest.approx([1e-3, 2e-3], rel=0.03), depths
    # the 5 mm plate is beyond the record's reach (4.7 mm): >= 95 % of it unresolved, the
    # held-out target [2 of 512 px "ok"; 83 "ok" at 2.7-3.9 mm before the reach test,
    # thermal.analysis_reach]
    sound = np.ones(result.thickness.flags.shape, dtype=bool)
    for _, rows, cols in PATCHES:
        sound[rows, cols] = False
    assert (result.thickness.flags[sound] == 0).mean() <= 0.05


def test_a_true_step_keeps_the_plain_model() -> None:
    opts = AnalysisOptionsModel(excitation="step", diffusivity_m2s=ALPHA)
    result = analyse(_record(lamp_s=0.0, drift_per_s=0.0), opts)
    assert result.material.model == "slab"
    assert result.material.semi_infinite_reference_m is None
    depths = _patch_depths(result.thickness.thickness_m)
    assert depths == pytest.approx([1e-3, 2e-3], rel=0.03), depths
