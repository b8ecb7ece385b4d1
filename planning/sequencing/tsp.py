"""Symmetric TSP: exact Held–Karp for small n, iterated 2-opt/Or-opt local search beyond.

The heuristic is an iterated local search (ILS): nearest-neighbour start, 2-opt + Or-opt with
10-nearest-neighbour candidate lists and don't-look bits, then repeated segment-local
double-bridge kicks, each followed by local search from the touched cities only and kept when
the tour is not longer. The kernels are compiled with numba (``cache=True``: the first call on a
machine compiles them once, ~5-10 s, later processes load the cache in ~0.3 s; either happens
once per process before the clock of the first solve starts, so it never eats a time limit).
``TspOptions.engine="auto"`` runs small instances (n <= ``python_max_n``) with the same search
in plain Python (``_python_ils``) instead, with its own smaller kick budget: importing numba and
loading its cache (~1.3 s of CPU) would cost more than the whole solve (``thermoplan tsp``).

Reproducibility: the result is a function of (input, seed, number of kicks). The kick budget
``TspOptions.max_kicks`` (default proportional to n) normally ends the search; ``time_limit_s``
is a safety cap, and when it is what stopped the search the result says so
(``stopped_by="time_limit"``) because the kick count then depends on the machine.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from planning.errors import SequencingError
from planning.sequencing import _python_ils as P

# the distance matrix is dense float64: 10 000 nodes are 0.8 GB, beyond that refuse
_MAX_DENSE_N = 10_000

__all__ = ["TourResult", "TspOptions", "held_karp", "solve_tsp", "tour_length"]


@dataclass(frozen=True)
class TspOptions:
    """Tuning of :func:`solve_tsp` (defaults were measured on TSPLIB eil51 … pr1002)."""

    # 10 nearest neighbours contain almost every optimal-tour edge of 2-D Euclidean instances
    # (Johnson & McGeoch); more candidates slow every scan for little gain.
    neighbours: int = 10
    # Or-opt moves segments of 1..3 cities (Or 1976); longer segments are 2-opt's job.
    max_segment: int = 3
    # double-bridge segments of 1..50 cities: local, so the repair is cheap, but longer than
    # any single 2-opt/Or-opt move can undo.
    kick_span: int = 50
    # kicks = kicks_per_node * n (+ min_kicks): measured 0.6 % above optimum on pr1002 in
    # 2-4 s on the shared 2-core machine (more kicks barely help); ends the search
    # deterministically, so the result does not depend on machine speed.
    kicks_per_node: int = 200
    min_kicks: int = 2000
    # explicit override of the kick budget (None = kicks_per_node * n + min_kicks).
    max_kicks: int | None = None
    # Held–Karp up to here: O(2^n n^2) is ~0.6 M steps at n = 12, instant; at 16 it is 16 M.
    exact_max_n: int = 12
    # "compiled": the numba kernels; "auto": plain Python up to python_max_n nodes, the kernels
    # beyond; "python": plain Python at any n (slow beyond a few hundred nodes).
    engine: Literal["compiled", "auto", "python"] = "compiled"
    # a plain-Python kick costs ~0.3 ms at n = 50-80 (the kernels: ~10 us); up to 80 nodes the
    # solve stays under ~0.1 s of CPU, less than the numba import it avoids.
    python_max_n: int = 80
    # plain-Python budget: python_kicks_per_node * n + python_min_kicks; measured <= 1.5 %
    # above optimum on eil51, berlin52, st70, eil76 and pr76 for seeds 0..9 (30-70 ms of CPU).
    python_kicks_per_node: int = 1
    python_min_kicks: int = 50

    def kick_budget(self, n: int) -> int:
        if self.max_kicks is not None:
            return int(self.max_kicks)
        return int(self.kicks_per_node * n + self.min_kicks)

    def uses_python(self, n: int) -> bool:
        """Whether an instance of ``n`` nodes is solved in plain Python (no numba)."""
        return self.engine == "python" or (self.engine == "auto" and n <= self.python_max_n)

    def python_kick_budget(self, n: int) -> int:
        if self.max_kicks is not None:
            return int(self.max_kicks)
        return int(self.python_kicks_per_node * n + self.python_min_kicks)


@dataclass(frozen=True)
class TourResult:
    """A tour and how it was found.

    Attributes
    ----------
    tour : tuple of int
        0-based node indices, each once, starting at node 0 (closed) or at the smaller end
        (open path). For a closed tour the edge back to ``tour[0]`` is implied, not repeated.
    length : float
        Sum of the edge weights along the tour (including the closing edge when ``closed``).
    method : str
        ``"trivial"``, ``"held_karp"`` (proven optimal) or ``"ils"``.
    wall_time_s : float
        Wall time of the solve.
    closed : bool
        Whether the tour returns to its start.
    optimal : bool
        True when the method proves optimality (Held–Karp, n <= 3).
    kicks : int
        Number of ILS kicks performed (0 for exact methods).
    stopped_by : str
        ``"exact"``, ``"kick_budget"`` or ``"time_limit"``.
    """

    tour: tuple[int, ...]
    length: float
    method: str
    wall_time_s: float
    closed: bool = True
    optimal: bool = False
    kicks: int = 0
    stopped_by: str = "exact"


def tour_length(D: np.ndarray, tour: np.ndarray | tuple[int, ...], closed: bool = True) -> float:
    """Length of ``tour`` (node indices) under the (n, n) matrix ``D``."""
    t = np.asarray(tour, dtype=np.int64)
    s = float(D[t[:-1], t[1:]].sum())
    return s + float(D[t[-1], t[0]]) if closed else s


def _as_matrix(data: np.ndarray, kind: str) -> np.ndarray:
    a = np.asarray(data, dtype=np.float64)
    if a.ndim != 2:
        raise SequencingError(f"D_or_coords: expected a 2-D array, got shape {a.shape}")
    if kind == "auto":
        kind = "matrix" if a.shape[0] == a.shape[1] and a.shape[0] > 3 else "coords"
    if kind == "coords":
        if a.shape[0] > _MAX_DENSE_N:
            raise SequencingError(
                f"coords: n={a.shape[0]} nodes; the solver uses a dense distance matrix "
                f"({a.shape[0] ** 2 * 8 / 1e9:.1f} GB), allowed n <= {_MAX_DENSE_N}"
            )
        if a.shape[1] not in (1, 2, 3):
            raise SequencingError(f"coords: expected (n, 2) or (n, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise SequencingError("coords: every coordinate must be finite")
        diff = a[:, None, :] - a[None, :, :]
        return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    if a.shape[0] != a.shape[1]:
        raise SequencingError(f"D: expected a square (n, n) matrix, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SequencingError("D: every entry must be finite")
    scale = max(float(np.abs(a).max()), 1.0)
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-9 * scale):
        raise SequencingError("D: the matrix must be symmetric (asymmetric TSP is not supported)")
    return a


def neighbour_lists(D: np.ndarray, k: int) -> np.ndarray:
    """(n, k) int64: for each node its k nearest other nodes, nearest first (ties by index)."""
    n = D.shape[0]
    k = max(1, min(k, n - 1))
    work = D.copy()
    np.fill_diagonal(work, np.inf)
    order = np.argsort(work, axis=1, kind="stable")
    return np.ascontiguousarray(order[:, :k]).astype(np.int64)


def held_karp(D: np.ndarray) -> tuple[float, tuple[int, ...]]:
    """Exact optimal closed tour of a small symmetric or asymmetric (n, n) matrix, n <= 18.

    Returns
    -------
    (float, tuple of int)
        Optimal length and a tour starting at node 0.
    """
    a = np.ascontiguousarray(D, dtype=np.float64)
    n = a.shape[0]
    if n > 18:
        raise SequencingError(f"held_karp: n={n} is too large; allowed n <= 18 (O(2^n n^2))")
    if n <= 3:
        t = tuple(range(n))
        return (tour_length(a, t) if n > 1 else 0.0), t
    from planning.sequencing import _kernels as K  # numba: only when asked for

    length, tour = K.held_karp(a)
    return float(length), tuple(int(c) for c in tour)


def _canonical(tour: np.ndarray, closed: bool) -> tuple[int, ...]:
    t = [int(c) for c in tour]
    if closed:
        k = t.index(0)
        t = t[k:] + t[:k]
        if len(t) > 2 and t[1] > t[-1]:
            t = [t[0], *t[1:][::-1]]
    elif t[0] > t[-1]:
        t = t[::-1]
    return tuple(t)


def _python_ils(
    D: np.ndarray, options: TspOptions, seed: int, deadline: float, start: np.ndarray | None
) -> tuple[np.ndarray, int, str]:
    """:func:`_ils` in plain Python (``_python_ils``), seeded by ``random.Random(seed)``."""
    eps = 1e-10 * max(float(np.abs(D).max()), 1e-300)
    rows: list[list[float]] = D.tolist()
    neigh: list[list[int]] = neighbour_lists(D, options.neighbours).tolist()
    # random.Random, not numpy's generator: numpy.random alone costs ~40 ms to import
    begin = None if start is None else [int(c) for c in start]
    budget = options.python_kick_budget(len(rows))
    tour, kicks, stopped = P.ils(
        rows, neigh, begin, seed=seed, kicks=budget, deadline=deadline, eps=eps,
        max_seg=options.max_segment, span=options.kick_span,
    )  # fmt: skip
    return np.asarray(tour, dtype=np.int64), kicks, stopped


def _ils(
    D: np.ndarray, options: TspOptions, seed: int, deadline: float, start: np.ndarray | None
) -> tuple[np.ndarray, int, str]:
    from planning.sequencing import _kernels as K  # numba: imported by the compiled path only

    n = D.shape[0]
    eps = 1e-10 * max(float(np.abs(D).max()), 1e-300)
    neigh = neighbour_lists(D, options.neighbours)
    rng = np.random.default_rng(seed)
    first = int(rng.integers(n))
    tour = K.nearest_neighbour_tour(D, first) if start is None else start.copy()
    pos = K.optimise_from(D, neigh, tour, eps, options.max_segment)
    state = np.array([rng.integers(1, 2**63 - 1)], dtype=np.uint64)
    budget = options.kick_budget(n)
    span = max(1, min(options.kick_span, (n - 2) // 2))
    done, chunk = 0, 64
    while done < budget:
        if time.perf_counter() >= deadline:
            return tour, done, "time_limit"
        step = min(chunk, budget - done)
        t0 = time.perf_counter()
        K.ils_run(D, neigh, tour, pos, state, step, span, eps, options.max_segment)
        done += step
        elapsed = time.perf_counter() - t0
        # aim for ~50 ms per chunk so the deadline is honoured within that slack
        chunk = int(min(max(step * 0.05 / max(elapsed, 1e-6), 16), 1_000_000))
    return tour, done, "kick_budget"


def _start_tour(
    initial_tour: np.ndarray | tuple[int, ...] | None, n: int, closed: bool
) -> np.ndarray | None:
    """The checked (n,) start permutation (with the free-end node of an open path), or None."""
    if initial_tour is None:
        return None
    start = np.asarray(initial_tour, dtype=np.int64)
    if sorted(start.tolist()) != list(range(n)):
        raise SequencingError(f"initial_tour: must be a permutation of 0..{n - 1}")
    if not closed:
        start = np.append(start, n)  # the free-end dummy node closes the path
    return start


def _padded(D: np.ndarray, closed: bool) -> np.ndarray:
    """D, or for an open path D with an extra node at distance 0 from every node."""
    if closed:
        return D
    n = D.shape[0]
    work = np.zeros((n + 1, n + 1))
    work[:n, :n] = D
    return work


def solve_tsp(
    D_or_coords: np.ndarray,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    closed: bool = True,
    kind: Literal["auto", "matrix", "coords"] = "auto",
    options: TspOptions | None = None,
    initial_tour: np.ndarray | tuple[int, ...] | None = None,
) -> TourResult:
    """Shortest tour through all nodes (symmetric TSP).

    Parameters
    ----------
    D_or_coords : numpy.ndarray
        Either an (n, n) symmetric float distance matrix, or (n, d) coordinates (d = 1..3) whose
        Euclidean distances (unrounded) are used. ``kind="auto"`` treats square arrays with
        n > 3 as matrices; pass ``kind`` to disambiguate. For TSPLIB rounding build the matrix
        with :func:`planning.sequencing.tsplib_distance_matrix`.
    time_limit_s : float
        Wall-time cap in seconds (the kick budget of ``options`` normally ends the search first).
    seed : int
        Seed of every random choice (start city, kicks).
    closed : bool
        True: a cycle; False: a Hamiltonian path with free end points (solved as a cycle through
        an extra node at distance 0 from all).
    options : TspOptions, optional
        Search tuning.
    initial_tour : array-like of int, optional
        (n,) permutation to start the local search from (default: nearest neighbour from a
        seeded random city); the result is never longer than it. Ignored by exact methods.

    Raises
    ------
    planning.errors.SequencingError
        Malformed, non-finite or asymmetric input, or a non-positive time limit.
    """
    t_start = time.perf_counter()
    opts = options or TspOptions()
    if not time_limit_s > 0:
        raise SequencingError(f"time_limit_s={time_limit_s}: must be > 0 seconds")
    D = _as_matrix(D_or_coords, kind)
    n = D.shape[0]
    python = opts.uses_python(n + (not closed))
    if not python:
        from planning.sequencing import _kernels as K

        K.warm_up("tsp")  # a cold numba cache compiles here, outside the time limit
        t_start = time.perf_counter()
    if n == 0:
        raise SequencingError("D_or_coords: at least one node is required")
    work = _padded(D, closed)
    m = work.shape[0]
    kicks, stopped, method, optimal = 0, "exact", "held_karp", True
    if m <= 3:
        raw = np.arange(m)
        method = "trivial"
    elif m <= opts.exact_max_n:
        raw = np.asarray((P.held_karp(work.tolist()) if python else held_karp(work))[1])
    else:
        work = np.ascontiguousarray(work)
        start = _start_tour(initial_tour, n, closed)
        search = _python_ils if python else _ils
        raw, kicks, stopped = search(work, opts, seed, t_start + time_limit_s, start)
        method, optimal = "ils", False
    if not closed:
        k = int(np.flatnonzero(raw == n)[0])
        raw = np.concatenate([raw[k + 1 :], raw[:k]])
    tour = _canonical(raw, closed)
    return TourResult(
        tour=tour,
        length=tour_length(D, tour, closed) if n > 1 else 0.0,
        method=method,
        wall_time_s=time.perf_counter() - t_start,
        closed=closed,
        optimal=optimal,
        kicks=kicks,
        stopped_by=stopped,
    )
