"""The thickness-drift statistic (thermal.adequacy_drift) against exact linear pieces and a
seeded Monte-Carlo of its stated 1-sigma."""

from __future__ import annotations

import numpy as np
import pytest

from thermal.adequacy_drift import thickness_drift

# 8 bins whose relative sensitivity falls from 1 to 0 (a flash on a slab, normalised at the
# plateau); the onset is s > 0.5 (the midpoint of that range), the approach the rest
S = np.linspace(1.0, 0.0, 8)
COUNTS = np.array([1.0, 2, 4, 8, 16, 32, 64, 128])


def _maps(values: np.ndarray) -> np.ndarray:
    return np.broadcast_to(values[:, None, None], (values.size, 1, 1)).copy()


def test_drift_is_the_difference_of_the_halves_slopes() -> None:
    # u = a + b s in each half, with different (a, b): the drift is b_onset - b_approach,
    # whatever the intercepts (the amplitude each half would take)
    onset = S > 0.5
    u = np.where(onset, 0.01 + 0.07 * S, -0.02 + 0.03 * S)
    valid = np.ones((S.size, 1, 1), dtype=bool)
    v = _maps(np.full(S.size, 1e-8))
    drift, sigma = thickness_drift(_maps(u), _maps(S), v, COUNTS, valid)
    assert abs(drift[0, 0] - 0.04) < 1e-12
    # one line through both halves (a wall of another thickness): no drift
    drift, _ = thickness_drift(_maps(0.003 + 0.05 * S), _maps(S), v, COUNTS, valid)
    assert abs(drift[0, 0]) < 1e-12
    assert 0 < sigma[0, 0] < 1e-3


def test_drift_sigma_matches_a_seeded_monte_carlo() -> None:
    rng = np.random.default_rng(7)
    var = 1e-4 / COUNTS  # a bin's relative variance falls with its frames
    trials = 4000
    u = rng.normal(0.0, np.sqrt(var)[:, None], (S.size, trials))[:, None, :]
    s = np.broadcast_to(S[:, None, None], u.shape)
    v = np.broadcast_to(var[:, None, None], u.shape)
    drift, sigma = thickness_drift(u, s, v, COUNTS, np.ones(u.shape, dtype=bool))
    assert abs(np.std(drift) / sigma[0, 0] - 1) < 0.05  # 4000 draws: 1.1 % standard error
    assert abs(np.mean(drift)) < 4 * sigma[0, 0] / np.sqrt(trials)


def test_a_record_ending_early_in_the_approach_takes_its_last_two_bins() -> None:
    # one bin below the midpoint of s: the approach is the last two bins; against numpy's
    # weighted line fits of each half (polyfit weighs residuals by sqrt of the frames)
    s = np.array([1.0, 0.98, 0.95, 0.9, 0.2])
    counts = np.array([1.0, 2, 4, 8, 16])
    u = np.array([0.004, 0.001, -0.002, 0.003, -0.001])
    valid = np.ones((5, 1, 1), dtype=bool)
    drift, _ = thickness_drift(_maps(u), _maps(s), _maps(np.full(5, 1e-8)), counts, valid)
    on, ap = slice(0, 3), slice(3, 5)
    b_on = np.polyfit(s[on], u[on], 1, w=np.sqrt(counts[on]))[0]
    b_ap = np.polyfit(s[ap], u[ap], 1, w=np.sqrt(counts[ap]))[0]
    assert drift[0, 0] == pytest.approx(b_on - b_ap, rel=1e-9)


def test_a_record_without_the_rear_wall_gives_no_drift() -> None:
    # every valid bin still semi-infinite (s = 1): no half has a slope, nothing is judged
    valid = np.zeros((S.size, 1, 1), dtype=bool)
    valid[:5] = True
    s = _maps(np.r_[np.ones(5), np.zeros(3)])
    drift, sigma = thickness_drift(_maps(0.01 * S), s, _maps(np.full(S.size, 1e-8)), COUNTS, valid)
    assert np.isnan(drift[0, 0]) and np.isnan(sigma[0, 0])
