"""Viewpoint sequencing as a generalised TSP (GTSP) in joint space.

Every viewpoint i offers several IK branches ``branches[i]`` (joint configurations reaching the
same camera pose). A sequence starts at ``home``, visits every viewpoint once through exactly one
of its branches and returns home; its cost is the sum of :func:`joint_travel_time` over the legs.

Solvers
-------
* exact (small instances): Held–Karp over (set of visited viewpoints, last branch),
  O(2^n N^2) with N the number of branches; used when that work is below
  ``SequencingOptions.exact_max_work``.
* heuristic: alternate (a) a TSP over the currently chosen branches (the ILS of
  :mod:`planning.sequencing.tsp`), (b) the exact branch choice for that fixed order (shortest
  path through the layered graph of branches, a DP), (c) cluster re-insertion: remove one
  viewpoint and re-insert it at the best position with its best branch; repeat until no step
  improves. Several starts (central branches, branches nearest home, an order from the
  cluster-level minimum-cost matrix, random branches) keep the best.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from api_schemas.kinds.sequence import SequenceResultModel
from planning.errors import SequencingError
from planning.sequencing import _kernels as K
from planning.sequencing.travel_time import LimitsLike, travel_time_matrix
from planning.sequencing.tsp import TspOptions, solve_tsp

__all__ = [
    "HOME_STOP",
    "LegTimes",
    "SequenceResult",
    "SequencingOptions",
    "branch_dp",
    "greedy_sequence",
    "sequence_viewpoints",
]


# A stop is (viewpoint, branch); home is HOME_STOP. ``LegTimes`` maps (from stop, to stop) to a
# leg time (s) that replaces the straight-line estimate, e.g. the time of a planned detour.
HOME_STOP = (-1, 0)
Stop = tuple[int, int]
LegTimes = Mapping[tuple[Stop, Stop], float]


@dataclass(frozen=True)
class SequencingOptions:
    """Tuning of :func:`sequence_viewpoints`."""

    # Held–Karp work 2^n N^2 below this is exact and takes well under a second in numba.
    exact_max_work: float = 2e7
    # starts of the heuristic: central branches, nearest-home branches, cluster-matrix order,
    # then random branches; 6 gave the oracle optimum on all small benchmark instances.
    restarts: int = 6
    # kicks of each inner TSP solve per node: the inner TSPs are small (tens of nodes), warm
    # started from the current order and solved many times; 20 matched 50 on the benchmark.
    tsp_kicks_per_node: int = 20
    # cap on alternation rounds per start (each strictly improves, usually 2-4 are needed).
    max_rounds: int = 20
    # ILS rounds after the starts: re-pick the branches of a random 15 % of the viewpoints
    # and re-optimise; escapes the branch-choice local optima the starts end in.
    perturbations: int = 12
    perturb_fraction: float = 0.15


@dataclass(frozen=True, eq=False)
class SequenceResult:
    """A visiting sequence of the viewpoints.

    Attributes
    ----------
    order : tuple of int
        Viewpoint indices (into ``branches``) in visiting order; home is not listed.
    branch_index : tuple of int
        ``branch_index[k]`` is the branch of viewpoint ``order[k]`` (aligned with ``order``).
    q_sequence : numpy.ndarray
        (n, dof) float64 joint configurations visited, in order (home excluded), rad.
    cost_s : float
        Total estimated travel time home -> ... -> home, s.
    leg_times_s : tuple of float
        n + 1 leg times: home->first, ..., last->home, s.
    method : str
        ``"exact"``, ``"gtsp_ils"``, ``"greedy"`` or ``"trivial"``.
    wall_time_s : float
        Wall time of the solve.
    optimal : bool
        True when proven optimal (exact method).
    """

    order: tuple[int, ...]
    branch_index: tuple[int, ...]
    q_sequence: np.ndarray
    cost_s: float
    leg_times_s: tuple[float, ...]
    method: str
    wall_time_s: float
    optimal: bool = False

    def branch_of(self, viewpoint: int) -> int:
        """Branch index chosen for viewpoint ``viewpoint``."""
        return self.branch_index[self.order.index(viewpoint)]

    def to_schema(self) -> SequenceResultModel:
        return SequenceResultModel(
            order=[int(i) for i in self.order],
            branch_index=[int(i) for i in self.branch_index],
            q_sequence_rad=[[float(x) for x in q] for q in self.q_sequence],
            cost_s=float(self.cost_s),
            leg_times_s=[float(t) for t in self.leg_times_s],
            method=str(self.method),
        )


@dataclass(frozen=True)
class _Problem:
    T: np.ndarray  # (N, N) travel times, node 0 = home
    cluster_of: np.ndarray  # (N,) viewpoint of each node (-1 for home)
    nodes: tuple[np.ndarray, ...]  # node ids of each viewpoint's branches
    configs: np.ndarray  # (N, dof)

    @property
    def flat_ids(self) -> np.ndarray:
        return np.arange(1, self.T.shape[0], dtype=np.int64)  # nodes are numbered by viewpoint

    @property
    def offsets(self) -> np.ndarray:
        """CSR offsets into ``flat_ids``: viewpoint c owns flat_ids[offsets[c]:offsets[c + 1]]."""
        sizes = np.array([len(ids) for ids in self.nodes], dtype=np.int64)
        return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)


def _override(T: np.ndarray, nodes: Sequence[np.ndarray], leg_times: LegTimes) -> None:
    """Write known leg times over the straight-line estimates (in place)."""

    def node(stop: Stop) -> int:
        if stop == HOME_STOP:
            return 0
        v, b = stop
        if not (0 <= v < len(nodes) and 0 <= b < len(nodes[v])):
            raise SequencingError(f"leg_times: stop {stop} is neither home nor a branch")
        return int(nodes[v][b])

    for (a, b), t in leg_times.items():
        if not (np.isfinite(t) and t >= 0):
            raise SequencingError(f"leg_times[{a}, {b}] = {t}: must be finite and >= 0 s")
        T[node(a), node(b)] = t


def _build(
    branches: Sequence[Sequence[np.ndarray]],
    home: np.ndarray,
    limits: LimitsLike,
    leg_times: LegTimes | None = None,
):
    h = np.asarray(home, dtype=np.float64)
    if h.ndim != 1 or not np.all(np.isfinite(h)):
        raise SequencingError(f"home: expected a finite (dof,) array, got shape {h.shape}")
    rows = [h]
    cluster = [-1]
    nodes = []
    for i, br in enumerate(branches):
        if len(br) == 0:
            raise SequencingError(f"branches[{i}]: viewpoint {i} has no IK branch; need >= 1")
        ids = []
        for b, q in enumerate(br):
            qa = np.asarray(q, dtype=np.float64)
            if qa.shape != h.shape or not np.all(np.isfinite(qa)):
                raise SequencingError(
                    f"branches[{i}][{b}]: expected a finite {h.shape} joint vector, got {qa.shape}"
                )
            ids.append(len(rows))
            rows.append(qa)
            cluster.append(i)
        nodes.append(np.array(ids, dtype=np.int64))
    try:
        v, a = limits.velocity, limits.acceleration
    except AttributeError as exc:
        raise SequencingError("limits: needs 'velocity' and 'acceleration' arrays") from exc
    configs = np.array(rows)
    T = travel_time_matrix(configs, None, v, a)
    if leg_times:
        _override(T, nodes, leg_times)
    return _Problem(T, np.array(cluster, dtype=np.int64), tuple(nodes), configs)


def branch_dp(T: np.ndarray, layers: Sequence[np.ndarray]) -> tuple[float, list[int]]:
    """Exact best node per layer for a fixed layer order, from node 0 and back to it.

    Parameters
    ----------
    T : numpy.ndarray
        (N, N) float64 leg costs; node 0 is the start and end.
    layers : sequence of numpy.ndarray
        Node ids available in each visited layer, in visiting order.

    Returns
    -------
    (float, list of int)
        Minimum cost and the chosen node of each layer.
    """
    if not layers:
        return 0.0, []
    cost = T[0, layers[0]].copy()
    back = []
    for prev, cur in itertools.pairwise(layers):
        total = cost[:, None] + T[np.ix_(prev, cur)]
        arg = np.argmin(total, axis=0)
        back.append(arg)
        cost = total[arg, np.arange(len(cur))]
    final = cost + T[layers[-1], 0]
    k = int(np.argmin(final))
    chosen = [k]
    for arg in reversed(back):
        k = int(arg[k])
        chosen.append(k)
    chosen.reverse()
    return float(final[chosen[-1]]), [int(layers[i][c]) for i, c in enumerate(chosen)]


def _seq_cost(T: np.ndarray, seq: list[int]) -> float:
    full = [0, *seq, 0]
    return float(T[full[:-1], full[1:]].sum())


def _reinsert(P: _Problem, seq: list[int], eps: float) -> list[int]:
    """Cluster re-insertion sweeps (remove a viewpoint, insert its best branch at the best edge)."""
    if len(seq) < 2:
        return seq
    out = K.gtsp_reinsert(
        P.T, np.asarray(seq, dtype=np.int64), P.cluster_of, P.offsets, P.flat_ids, eps
    )
    return [int(v) for v in out]


def _order_by_tsp(
    P: _Problem, seq_nodes: list[int], opts: SequencingOptions, seed: int, deadline: float
) -> list[int]:
    """TSP over home + the given nodes; returns the nodes in tour order after home."""
    ids = np.array([0, *seq_nodes])
    sub = np.ascontiguousarray(P.T[np.ix_(ids, ids)])
    sub = 0.5 * (sub + sub.T)
    budget = max(deadline - time.perf_counter(), 1e-3)
    tsp_opts = TspOptions(kicks_per_node=opts.tsp_kicks_per_node, min_kicks=200)
    # warm start from the current order, so the inner TSP can only improve on it
    res = solve_tsp(
        sub,
        time_limit_s=budget,
        seed=seed,
        kind="matrix",
        options=tsp_opts,
        initial_tour=np.arange(len(ids)),
    )
    return [int(ids[i]) for i in res.tour[1:]]


def _starts(P: _Problem, n_starts: int, rng: np.random.Generator) -> list[list[int]]:
    """Initial branch choices (one node per viewpoint, in viewpoint order)."""
    T, nodes = P.T, P.nodes
    to_cluster = np.stack([T[:, ids].min(axis=1) for ids in nodes], axis=1)  # (N, n)
    centrality = to_cluster.sum(axis=1) + T[:, 0]
    starts = [
        [int(ids[np.argmin(centrality[ids])]) for ids in nodes],
        [int(ids[np.argmin(T[0, ids])]) for ids in nodes],
    ]
    while len(starts) < n_starts:
        starts.append([int(ids[rng.integers(len(ids))]) for ids in nodes])
    return starts[:n_starts]


def _cluster_order(P: _Problem, seed: int, deadline: float) -> list[int]:
    """Viewpoint order from a TSP on the cluster-level minimum travel times."""
    n = len(P.nodes)
    groups = [np.array([0]), *P.nodes]
    M = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        for j in range(i + 1, n + 1):
            M[i, j] = M[j, i] = P.T[np.ix_(groups[i], groups[j])].min()
    budget = max(deadline - time.perf_counter(), 1e-3)
    res = solve_tsp(M, time_limit_s=budget, seed=seed, kind="matrix")
    return [c - 1 for c in res.tour[1:]]


def _improve(P: _Problem, seq: list[int], opts: SequencingOptions, seed: int, deadline: float):
    eps = 1e-12 * max(float(P.T.max()), 1.0)
    best_seq, best = seq, _seq_cost(P.T, seq)
    for r in range(opts.max_rounds):
        seq = _order_by_tsp(P, seq, opts, seed + r, deadline)
        _, seq = branch_dp(P.T, [P.nodes[P.cluster_of[v]] for v in seq])
        seq = _reinsert(P, seq, eps)
        _, seq = branch_dp(P.T, [P.nodes[P.cluster_of[v]] for v in seq])
        cost = _seq_cost(P.T, seq)
        if cost < best - eps:
            best_seq, best = seq, cost
        else:
            break
        if time.perf_counter() >= deadline:
            break
    return best_seq, best


def _perturb(P: _Problem, seq: list[int], fraction: float, rng: np.random.Generator) -> list[int]:
    """Re-pick the branch of a random fraction of the viewpoints (order kept)."""
    out = list(seq)
    k = max(1, round(fraction * len(seq)))
    for pos in rng.choice(len(seq), size=min(k, len(seq)), replace=False):
        ids = P.nodes[P.cluster_of[out[pos]]]
        out[pos] = int(ids[rng.integers(len(ids))])
    return out


def _heuristic(P: _Problem, opts: SequencingOptions, seed: int, deadline: float) -> list[int]:
    rng = np.random.default_rng(seed)
    best_seq: list[int] = []
    best = np.inf
    starts = _starts(P, max(opts.restarts, 1), rng)
    order = _cluster_order(P, seed, deadline)
    _, dp_seq = branch_dp(P.T, [P.nodes[c] for c in order])
    starts.insert(1, dp_seq)
    for s, start in enumerate(starts[: max(opts.restarts, 1)]):
        seq, cost = _improve(P, list(start), opts, seed + 1000 * s, deadline)
        if cost < best:
            best, best_seq = cost, seq
        if time.perf_counter() >= deadline:
            return best_seq
    # iterated local search on the best: perturb some branch choices, re-optimise, keep if better
    for r in range(opts.perturbations):
        if time.perf_counter() >= deadline:
            break
        start = _perturb(P, best_seq, opts.perturb_fraction, rng)
        seq, cost = _improve(P, start, opts, seed + 7919 * (r + 1), deadline)
        if cost < best - 1e-12 * best:
            best, best_seq = cost, seq
    return best_seq


def _result(P: _Problem, seq: list[int], method: str, t0: float, optimal: bool) -> SequenceResult:
    full = [0, *seq, 0]
    legs = tuple(float(P.T[a, b]) for a, b in itertools.pairwise(full))
    order = tuple(int(P.cluster_of[v]) for v in seq)
    bidx = tuple(int(np.flatnonzero(P.nodes[c] == v)[0]) for c, v in zip(order, seq, strict=True))
    dof = P.configs.shape[1]
    q = P.configs[seq] if seq else np.zeros((0, dof))
    return SequenceResult(
        order=order,
        branch_index=bidx,
        q_sequence=q.copy(),
        cost_s=float(sum(legs)),
        leg_times_s=legs,
        method=method,
        wall_time_s=time.perf_counter() - t0,
        optimal=optimal,
    )


def sequence_viewpoints(
    branches: Sequence[Sequence[np.ndarray]],
    home: np.ndarray,
    limits: LimitsLike,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    options: SequencingOptions | None = None,
    leg_times: LegTimes | None = None,
) -> SequenceResult:
    """Order the viewpoints and pick one IK branch each, minimising the joint travel time.

    Parameters
    ----------
    branches : sequence of sequences of numpy.ndarray
        ``branches[i]`` lists the (dof,) float64 IK solutions (rad) of viewpoint i; each list
        must be non-empty (filter unreachable viewpoints before sequencing).
    home : numpy.ndarray
        (dof,) float64 start and end configuration, rad.
    limits : LimitsLike
        Per-joint ``velocity`` (rad/s) and ``acceleration`` (rad/s^2), e.g. ``robot.limits``
        (apply any speed override to the limits before calling).
    time_limit_s : float
        Wall-time cap, s; the deterministic search budget normally ends first.
    seed : int
        Seed of every random choice.
    options : SequencingOptions, optional
        Search tuning.
    leg_times : mapping ((viewpoint, branch), (viewpoint, branch)) -> s, optional
        Known leg times replacing the straight-line estimate of those legs (home is
        ``HOME_STOP``); the motion stage passes the times of the legs it planned.

    Returns
    -------
    SequenceResult

    Raises
    ------
    planning.errors.SequencingError
        A viewpoint without branches, mismatched joint counts, non-finite values or bad limits.
    """
    K.warm_up()  # a cold numba cache compiles here, outside the time limit
    t0 = time.perf_counter()
    opts = options or SequencingOptions()
    if not time_limit_s > 0:
        raise SequencingError(f"time_limit_s={time_limit_s}: must be > 0 seconds")
    P = _build(branches, home, limits, leg_times)
    n = len(P.nodes)
    if n == 0:
        return _result(P, [], "trivial", t0, True)
    N = P.T.shape[0]
    if (2.0**n) * N * N <= opts.exact_max_work:
        _, seq = K.gtsp_held_karp(np.ascontiguousarray(P.T), P.cluster_of, n)
        return _result(P, [int(v) for v in seq], "exact", t0, True)
    seq = _heuristic(P, opts, seed, t0 + time_limit_s)
    # never worse than the nearest-neighbour baseline (a short search may end above it)
    nn = _nearest_neighbour(P)
    if _seq_cost(P.T, nn) < _seq_cost(P.T, seq):
        seq = nn
    return _result(P, seq, "gtsp_ils", t0, False)


def _nearest_neighbour(P: _Problem) -> list[int]:
    """From home, always the nearest (in travel time) node of an unvisited viewpoint."""
    visited = np.zeros(len(P.nodes), dtype=bool)
    seq: list[int] = []
    cur = 0
    for _ in range(len(P.nodes)):
        row = P.T[cur].copy()
        row[0] = np.inf
        row[visited[P.cluster_of.clip(0)] | (P.cluster_of < 0)] = np.inf
        cur = int(np.argmin(row))
        visited[P.cluster_of[cur]] = True
        seq.append(cur)
    return seq


def greedy_sequence(
    branches: Sequence[Sequence[np.ndarray]], home: np.ndarray, limits: LimitsLike
) -> SequenceResult:
    """Nearest-neighbour baseline: from the current configuration always move to the nearest
    (in travel time) branch of an unvisited viewpoint."""
    t0 = time.perf_counter()
    P = _build(branches, home, limits)
    return _result(P, _nearest_neighbour(P), "greedy", t0, False)
