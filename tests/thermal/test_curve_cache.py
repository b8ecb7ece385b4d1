"""The analysis' speed-ups give the values of the plain computations they replace."""

from __future__ import annotations

import numpy as np
import pytest

from thermal.analysis_options import Material
from thermal.heating import Heating
from thermal.ppt import PPTOptions, ppt
from thermal.thickness import phase_noise, wrap_phase
from thermal.thickness.forward import forward_curve, model_phase


def test_a_memoised_curve_is_the_forward_models_own_and_computed_once() -> None:
    calls: list[float] = []

    def forward(z: float, t: np.ndarray) -> np.ndarray:
        calls.append(z)
        return np.sqrt(t) / z

    t = np.linspace(0.0, 2.0, 41)
    first = forward_curve(forward, 2e-3, t)
    again = forward_curve(forward, 2e-3, t.copy())  # equal times, another array
    assert calls == [2e-3]
    np.testing.assert_array_equal(first, np.sqrt(t) / 2e-3)
    assert again is first
    with pytest.raises(ValueError):
        first[0] = 1.0  # shared between records: read-only
    forward_curve(forward, 2e-3, t[:-1])  # other times: computed
    assert len(calls) == 2
    phase = model_phase(forward, 2e-3, t, 0.05, PPTOptions())
    direct = ppt((np.sqrt(t) / 2e-3)[:, None, None], 0.05, PPTOptions()).phase[:, 0, 0]
    np.testing.assert_array_equal(phase, direct.astype(np.float64))


def test_equal_materials_share_one_forward_model() -> None:
    heating = Heating("pulse", 1.0, 5.0, source="metadata")
    a = Material("quadrupole_paper_cfrp", 4.2e-7, lag_s=0.3)
    assert a.forward(heating) is Material("quadrupole_paper_cfrp", 4.2e-7, lag_s=0.3).forward(
        Heating("pulse", 2.0, 5.0, source="user")  # the start and the source do not matter
    )
    assert a.forward(heating) is not Material("quadrupole_paper_cfrp", 4.3e-7, lag_s=0.3).forward(
        heating
    )
    t = np.linspace(0.1, 20.0, 50)
    assert a.forward(heating)(2e-3, t).shape == (50,)


def test_wrap_phase_is_the_angle_of_the_unit_phasor() -> None:
    x = np.random.default_rng(3).uniform(-50.0, 50.0, 10_000)
    w = wrap_phase(x)
    assert np.all((w >= -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(w, np.angle(np.exp(1j * x)), rtol=0, atol=1e-12)


def test_phase_noise_is_the_wrapped_neighbour_difference_median() -> None:
    rng = np.random.default_rng(4)
    phase = rng.uniform(-np.pi, np.pi, (7, 12, 15)).astype(np.float32)
    d = np.diff(phase, axis=2).reshape(7, -1)
    plain = np.median(np.abs(np.angle(np.exp(1j * d))), axis=1) / (0.6745 * np.sqrt(2.0))
    np.testing.assert_allclose(phase_noise(phase), plain, rtol=1e-5)
