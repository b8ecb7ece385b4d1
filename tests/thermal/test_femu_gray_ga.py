"""Gray-coded GA: coding oracles, known optima of standard functions, the Hamming cliff."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from thermal.femu.gray_ga import (
    GAOptions,
    GrayGAError,
    binary_to_gray,
    bits_for_resolution,
    decode,
    encode,
    gray_ga_minimize,
    gray_to_binary,
)


def test_gray_code_is_a_bijection_with_one_bit_between_neighbours() -> None:
    n = np.arange(1 << 12)
    g = binary_to_gray(n)
    assert np.array_equal(np.sort(g), n)
    assert np.array_equal(gray_to_binary(g), n)
    flips = np.array([bin(int(a ^ b)).count("1") for a, b in itertools.pairwise(g)])
    assert np.all(flips == 1)


def test_bits_follow_the_resolution_and_codes_round_trip() -> None:
    bounds = np.array([[100.0, 500.0], [2.0, 20.0]])
    bits = bits_for_resolution(bounds, np.array([1.0, 0.01]))
    for (lo, hi), nb, res in zip(bounds, bits, (1.0, 0.01), strict=True):
        assert (hi - lo) / ((1 << nb) - 1) <= res < (hi - lo) / ((1 << (nb - 1)) - 1)
    x = np.array([[100.0, 2.0], [500.0, 20.0], [250.0, 7.5]])
    back = decode(encode(x, bounds, bits, "gray"), bounds, bits, "gray")
    assert np.all(np.abs(back - x) <= np.array([0.5, 0.005]) + 1e-12)


def _sphere(x: np.ndarray) -> np.ndarray:
    return np.sum((x - np.array([0.3, -0.7, 1.1])) ** 2, axis=1)


def _rastrigin(x: np.ndarray) -> np.ndarray:
    return 10 * x.shape[1] + np.sum(x**2 - 10 * np.cos(2 * np.pi * x), axis=1)


def _l1_staircase(x: np.ndarray) -> np.ndarray:
    # Non-smooth and piecewise constant: |floor(4x) - 1| + |x - 0.6| summed (minimum at 0.6).
    return np.sum(np.abs(np.floor(4 * x) - 2) + np.abs(x - 0.6), axis=1)


@pytest.mark.parametrize(
    ("fn", "bounds", "x_opt", "tol"),
    [
        (_sphere, [[-2, 2]] * 3, [0.3, -0.7, 1.1], 0.02),
        (_rastrigin, [[-5.12, 5.12]] * 2, [0.0, 0.0], 0.02),
        (_l1_staircase, [[-1, 2]] * 2, [0.6, 0.6], 0.01),
    ],
)
def test_finds_known_optima(fn, bounds, x_opt, tol) -> None:  # type: ignore[no-untyped-def]
    r = gray_ga_minimize(fn, bounds, options=GAOptions(population=60, generations=120), seed=3)
    assert np.max(np.abs(r.x - np.array(x_opt))) < tol
    assert r.fun == pytest.approx(float(fn(np.array([x_opt]))[0]), abs=0.01)
    assert np.all(np.diff(r.best_per_generation) <= 0)  # elitism: best never lost


def _cliff(x: np.ndarray) -> np.ndarray:
    """Optimum at 512 = 0b1000000000; steeper on the right, so populations sit at 511."""
    v = x[:, 0]
    return np.asarray(np.where(v < 512, 512 - v, 5.0 * (v - 512)))


def test_gray_coding_crosses_the_hamming_cliff_that_stalls_plain_binary() -> None:
    hits = {}
    for enc in ("gray", "binary"):
        opts = GAOptions(population=20, generations=30, encoding=enc)
        found = [
            gray_ga_minimize(_cliff, [[0, 1023]], resolution=1.0, options=opts, seed=s).fun
            for s in range(16)
        ]
        hits[enc] = sum(f == 0.0 for f in found)
    assert hits["gray"] >= 14
    assert hits["binary"] <= 8
    assert hits["gray"] > hits["binary"]


def test_seeded_and_reproducible() -> None:
    a = gray_ga_minimize(_rastrigin, [[-5.12, 5.12]] * 2, seed=7)
    b = gray_ga_minimize(_rastrigin, [[-5.12, 5.12]] * 2, seed=7)
    c = gray_ga_minimize(_rastrigin, [[-5.12, 5.12]] * 2, seed=8)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.best_per_generation, b.best_per_generation)
    assert not np.array_equal(a.best_per_generation, c.best_per_generation)


def test_bad_input_names_the_field() -> None:
    with pytest.raises(GrayGAError, match="bounds"):
        gray_ga_minimize(_sphere, [[1.0, 0.0]])
    with pytest.raises(GrayGAError, match="population"):
        GAOptions(population=2)
    with pytest.raises(GrayGAError, match="resolution"):
        bits_for_resolution(np.array([[0.0, 1.0]]), 0.0)
