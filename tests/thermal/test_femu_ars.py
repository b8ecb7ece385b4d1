"""ARS: analytic optima with far fewer FE calls than the direct GA, cache, executors, vote."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

from thermal.errors import ThermalError
from thermal.femu import ARSOptions, BatchEvaluator, GAOptions, ars_minimize, gray_ga_minimize
from thermal.femu.surrogate import LinearSurrogate

CENTRE = np.array([0.3, -0.7, 1.1])


def sphere(x: np.ndarray) -> float:
    return float(np.sum((x - CENTRE) ** 2))


def rosenbrock_residual(x: np.ndarray) -> np.ndarray:
    """Rosenbrock as least squares: |r|^2 = 100 (y - x^2)^2 + (1 - x)^2, minimum at (1, 1)."""
    return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])


def two_wells(x: np.ndarray) -> float:
    return float(min(np.sum((x - 0.2) ** 2), np.sum((x - 0.8) ** 2)))


def ridge(x: np.ndarray) -> float:
    return float((x[0] - 0.3) ** 2)  # x[1] has no influence at all


def _ga_calls_to_reach(fn, bounds, target: float, seed: int) -> int:  # type: ignore[no-untyped-def]
    ev = BatchEvaluator(fn, 100_000)
    gray_ga_minimize(ev.batch_objective, bounds, options=GAOptions(generations=150), seed=seed)
    hit = [r.index for r in ev.runs if r.objective <= target]
    return hit[0] + 1 if hit else len(ev.runs) * 10


def test_sphere_optimum_with_a_tenth_of_the_ga_calls() -> None:
    bounds = [[-2.0, 2.0]] * 3
    r = ars_minimize(sphere, bounds, budget=150, seed=0)
    assert np.max(np.abs(r.x - CENTRE)) < 0.01
    assert r.n_fe <= 150
    assert _ga_calls_to_reach(sphere, bounds, r.fun, seed=0) >= 10 * r.n_fe


@pytest.mark.slow
def test_rosenbrock_residual_reaches_the_valley_floor() -> None:
    r = ars_minimize(rosenbrock_residual, [[-2.0, 2.0], [-1.0, 3.0]], budget=150, seed=0)
    assert np.max(np.abs(r.x - 1.0)) < 0.01
    assert r.fun < 3e-3
    target = r.fun**2  # the GA minimises the plain sum of squares

    def squared(x: np.ndarray) -> float:
        return float(np.sum(rosenbrock_residual(x) ** 2))

    assert _ga_calls_to_reach(squared, [[-2.0, 2.0], [-1.0, 3.0]], target, 0) >= 10 * r.n_fe


def test_budget_cache_and_history() -> None:
    calls: list[bytes] = []

    def counted(x: np.ndarray) -> float:
        calls.append(x.tobytes())
        return sphere(x)

    r = ars_minimize(counted, [[-2.0, 2.0]] * 3, budget=30, seed=1)
    assert r.n_fe == len(calls) == 30
    assert len(set(calls)) == len(calls)  # no input ever run twice
    assert [run.index for run in r.runs] == list(range(30))
    assert r.runs[0].batch == 0 and all(run.batch == 0 for run in r.runs[:9])  # CCD batch
    with pytest.raises(ThermalError, match="budget"):
        ars_minimize(sphere, [[-2.0, 2.0]] * 3, budget=8, seed=0)


def _signature(r):  # type: ignore[no-untyped-def]
    return [(run.x.tobytes(), run.objective, run.batch) for run in r.runs]


@pytest.mark.slow
def test_identical_on_any_executor() -> None:
    bounds = [[-2.0, 2.0], [-1.0, 3.0]]
    here = ars_minimize(rosenbrock_residual, bounds, budget=40, seed=5)
    with ThreadPoolExecutor(3) as pool:
        threads = ars_minimize(rosenbrock_residual, bounds, budget=40, seed=5, executor=pool)
    with ProcessPoolExecutor(2) as pool:
        procs = ars_minimize(rosenbrock_residual, bounds, budget=40, seed=5, executor=pool)
    assert _signature(here) == _signature(threads) == _signature(procs)
    assert np.array_equal(here.x, procs.x)


def test_two_equal_minima_are_reported_as_ill_posed() -> None:
    r = ars_minimize(two_wells, [[0.0, 1.0]] * 2, budget=120, seed=0, tolerance=1e-4)
    found = sorted(tuple(np.round(c.x, 2)) for c in r.clusters if c.objective < 1e-4)
    assert found == [(0.2, 0.2), (0.8, 0.8)]
    assert not r.illposed.unique and r.illposed.ill_posed
    assert r.illposed.second_minimum is not None
    assert sum(c.votes for c in r.clusters) == r.n_starts == 5


def test_an_uninfluential_parameter_is_minor_and_flat() -> None:
    r = ars_minimize(ridge, [[0.0, 1.0]] * 2, budget=60, seed=0, tolerance=1e-4)
    assert r.major == (0,) and r.influence[1] == 0.0
    assert abs(r.x[0] - 0.3) < 0.005
    assert r.illposed.flat_parameters == (1,) and r.illposed.flatness[1] > 0.9
    assert r.illposed.ill_posed


def test_single_start_well_posed_problem() -> None:
    r = ars_minimize(
        sphere,
        [[-2.0, 2.0]] * 3,
        budget=80,
        seed=0,
        options=ARSOptions(multistart=False),
        tolerance=1e-4,
    )
    assert r.n_starts == 1 and r.majority and r.illposed.unique
    assert np.max(np.abs(r.x - CENTRE)) < 0.02


def test_surrogate_is_exact_on_linear_data_and_falls_back_to_the_nearest_run() -> None:
    rng = np.random.default_rng(0)
    pts = rng.random((30, 3))
    coef = np.array([1.5, -2.0, 0.5])
    values = np.stack([pts @ coef + 0.25, -(pts @ coef)], axis=1)
    s = LinearSurrogate(pts, values)
    hull_q = 0.25 + 0.5 * rng.random((20, 3))
    inside = s._tri.find_simplex(hull_q) >= 0  # type: ignore[union-attr]
    q = hull_q[inside]
    assert q.shape[0] > 5
    np.testing.assert_allclose(s(q)[:, 0], q @ coef + 0.25, atol=1e-12)
    far = np.array([[5.0, 5.0, 5.0]])
    nearest = int(np.argmin(np.linalg.norm(pts - far, axis=1)))
    np.testing.assert_array_equal(s(far)[0], values[nearest])
