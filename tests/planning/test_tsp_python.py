"""The plain-Python TSP path (``TspOptions(engine="python"|"auto")``) against brute force,
Held–Karp and TSPLIB's published optima: small instances must not need numba, yet get tours of
the compiled search's quality."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planning.errors import SequencingError
from planning.sequencing import (
    TspOptions,
    held_karp,
    read_optimum,
    read_tsplib,
    solve_tsp,
    tour_length,
    tsplib_distance_matrix,
)

PY = TspOptions(engine="python")
PY_ILS = TspOptions(engine="python", exact_max_n=0)  # the heuristic even on tiny instances


def brute_force(D: np.ndarray, closed: bool = True) -> float:
    n = D.shape[0]
    if closed:
        tours = ((0, *p) for p in itertools.permutations(range(1, n)))
        return min(sum(D[t[k - 1], t[k]] for k in range(n)) for t in tours)
    paths = itertools.permutations(range(n))
    return min(sum(D[p[k], p[k + 1]] for k in range(n - 1)) for p in paths)


def euclidean(rng: np.random.Generator, n: int) -> np.ndarray:
    pts = rng.uniform(0, 100, size=(n, 2))
    return np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))


@pytest.mark.parametrize("n", [4, 6, 8])
def test_python_held_karp_equals_brute_force(rng, n):
    for _ in range(3):
        D = rng.integers(1, 30, size=(n, n)).astype(float)  # ties and triangle violations
        D = np.triu(D, 1) + np.triu(D, 1).T
        res = solve_tsp(D, options=PY)
        assert res.method == "held_karp" and res.optimal
        assert res.length == pytest.approx(brute_force(D), abs=1e-9)
        assert tour_length(D, res.tour) == pytest.approx(res.length, abs=1e-9)


@pytest.mark.parametrize("n", [8, 13, 15])
def test_python_ils_finds_the_optimum_of_small_instances(rng, n):
    for _ in range(3):
        D = euclidean(rng, n)
        res = solve_tsp(D, seed=1, options=PY_ILS)
        assert res.method == "ils" and res.kicks == n + 50
        assert sorted(res.tour) == list(range(n)) and res.tour[0] == 0
        assert res.length == pytest.approx(held_karp(D)[0], rel=1e-12)


@pytest.mark.parametrize("n", [6, 7])  # 8! open paths already take a second
def test_python_open_path_equals_brute_force(rng, n):
    D = euclidean(rng, n)
    for opts in (PY, PY_ILS):
        res = solve_tsp(D, closed=False, options=opts)
        assert not res.closed and sorted(res.tour) == list(range(n))
        assert res.length == pytest.approx(brute_force(D, closed=False))


def test_auto_dispatches_on_size_and_python_is_seeded(rng):
    pts = rng.uniform(size=(60, 2))
    auto = TspOptions(engine="auto", python_max_n=60)
    a, b = (solve_tsp(pts, seed=3, options=auto) for _ in range(2))
    assert a.tour == b.tour and a.kicks == 60 + 50  # the plain-Python budget
    assert solve_tsp(pts, seed=3, options=TspOptions(engine="auto", python_max_n=59)).kicks == (
        TspOptions().kick_budget(60)
    )
    seeds = {solve_tsp(pts, seed=s, options=TspOptions(engine="python", max_kicks=5)).tour
             for s in range(4)}  # fmt: skip
    assert len(seeds) > 1  # the seed really drives the search


def test_python_honours_the_time_limit_and_never_worsens_a_start(rng):
    pts = rng.uniform(size=(300, 2))
    res = solve_tsp(pts, time_limit_s=0.2, options=TspOptions(engine="python", max_kicks=10**9))
    assert res.stopped_by == "time_limit" and res.wall_time_s < 1.5
    assert sorted(res.tour) == list(range(300))
    D = euclidean(rng, 40)
    good = solve_tsp(D, seed=0, options=PY)
    warm = solve_tsp(D, seed=1, initial_tour=good.tour, options=TspOptions(engine="python",
                                                                          max_kicks=0))  # fmt: skip
    assert warm.length <= good.length + 1e-9
    with pytest.raises(SequencingError, match="initial_tour"):
        solve_tsp(D, initial_tour=[*range(39), 0], options=PY)


@pytest.mark.shared_data
@pytest.mark.parametrize("name", ["eil51", "berlin52", "st70", "eil76", "pr76"])
def test_python_tsplib_tours_within_two_percent_of_optimum(shared_data, name):
    # the same bound as the compiled search's TSPLIB test, for every instance the CLI's
    # "auto" engine sends to plain Python (n <= 80)
    path = shared_data / "tsplib" / f"{name}.tsp"
    D = tsplib_distance_matrix(read_tsplib(path))
    res = solve_tsp(D, seed=0, options=TspOptions(engine="auto"))
    optimum = read_optimum(path)
    assert res.method == "ils" and res.kicks == D.shape[0] + 50
    assert optimum is not None and optimum <= res.length <= 1.02 * optimum
