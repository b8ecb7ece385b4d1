"""The symmetric-TSP iterated local search in plain Python, for small instances.

The same search as the compiled kernels (``_kernels``): nearest-neighbour start, 2-opt and
Or-opt (segments of 1..``max_segment`` cities, either orientation) over K-nearest-neighbour
candidates with a queue of active cities, then segment-local double-bridge kicks, each repaired
from the touched cities and kept when the tour is not longer. It exists because importing numba
and loading the cached kernels costs ~1.3 s of CPU per process, while up to ~80 cities this
search needs tens of milliseconds (a kick ~0.3 ms): ``thermoplan tsp`` on a small TSPLIB file
should not pay numba. Tours are Python lists; a move rebuilds the list (O(n), cheap at this n).
The random generator is :class:`random.Random` seeded by the caller.
"""

from __future__ import annotations

import random
import time
from collections.abc import Iterable

__all__ = ["held_karp", "ils", "nearest_neighbour", "tour_length"]

Matrix = list[list[float]]
_Move = tuple[list[int], tuple[int, ...]]  # the new tour and the cities whose edges changed


def tour_length(D: Matrix, tour: list[int]) -> float:
    """Length of the closed ``tour``."""
    return sum(D[tour[k - 1]][tour[k]] for k in range(len(tour)))


def held_karp(D: Matrix) -> tuple[float, list[int]]:
    """Optimal closed tour from city 0 by dynamic programming over subsets, O(2^n n^2) (plain
    Python: ~0.1 s at n = 12, the largest the solver sends here)."""
    n, inf = len(D), float("inf")
    full = 1 << (n - 1)  # city j >= 1 is bit j - 1
    # cost[mask][j]: shortest path from 0 through exactly the cities of mask, ending at j
    cost = [[inf] * n for _ in range(full)]
    parent = [[-1] * n for _ in range(full)]
    for j in range(1, n):
        cost[1 << (j - 1)][j] = D[0][j]
    for mask in range(1, full):
        for j in range(1, n):
            cj = cost[mask][j]
            if cj == inf:
                continue
            for k in range(1, n):
                bit = 1 << (k - 1)
                if not mask & bit and cj + D[j][k] < cost[mask | bit][k]:
                    cost[mask | bit][k] = cj + D[j][k]
                    parent[mask | bit][k] = j
    mask = full - 1
    best, j = min((cost[mask][j] + D[j][0], j) for j in range(1, n))
    back = []
    while j > 0:
        back.append(j)
        j, mask = parent[mask][j], mask ^ (1 << (j - 1))
    return best, [0, *back[::-1]]


def nearest_neighbour(D: Matrix, first: int) -> list[int]:
    """Greedy tour from ``first``: always on to the nearest unvisited city (ties: lower index)."""
    left = set(range(len(D))) - {first}
    tour = [first]
    while left:
        row = D[tour[-1]]
        tour.append(min(left, key=lambda c: (row[c], c)))
        left.discard(tour[-1])
    return tour


def _two_opt(D: Matrix, neigh: list[list[int]], tour: list[int], pos: list[int], a: int,
             eps: float) -> _Move | None:  # fmt: skip
    """The first improving 2-opt move adding the edge (a, c), c a candidate of a."""
    n, Da, pa = len(tour), D[a], pos[a]
    for fwd in (True, False):
        b = tour[(pa + 1) % n] if fwd else tour[pa - 1]
        for c in neigh[a]:
            g1 = Da[b] - Da[c]
            if g1 <= eps:  # candidates are sorted: no later c can gain either
                break
            pc = pos[c]
            d = tour[(pc + 1) % n] if fwd else tour[pc - 1]
            if c == b or d == a or g1 + D[c][d] - D[b][d] <= eps:
                continue
            # forward: a b .. c d -> a c .. b d (reverse b..c); backward: reverse c..b
            i, j = (pos[b], pc) if fwd else (pc, pos[b])
            r = tour[i:] + tour[:i]
            m = (j - i) % n
            r[: m + 1] = r[m::-1]
            return r, (a, b, c, d)
    return None


def _insert(tour: list[int], start: int, length: int, c: int, d: int, flip: bool) -> list[int]:
    """``tour`` with its segment of ``length`` cities at ``start`` moved between c and d."""
    r = tour[start:] + tour[:start]
    seg, rest = r[:length], r[length:]
    if flip:
        seg = seg[::-1]
    k = rest.index(c)
    if rest[(k + 1) % len(rest)] == d:
        rest[k + 1 : k + 1] = seg
    else:  # d precedes c: the segment reads d .. c, i.e. reversed
        rest[k:k] = seg[::-1]
    return rest


def _or_opt(D: Matrix, neigh: list[list[int]], tour: list[int], pos: list[int], a: int,
            eps: float, max_seg: int) -> _Move | None:  # fmt: skip
    """The first improving move of the segment starting at a (forward) next to a candidate."""
    n, pa = len(tour), pos[a]
    p = tour[pa - 1]
    for length in range(1, min(max_seg, n - 3) + 1):
        e, q = tour[(pa + length - 1) % n], tour[(pa + length) % n]
        gain = D[p][a] + D[e][q] - D[p][q]
        if gain <= eps:
            continue
        seg = {tour[(pa + k) % n] for k in range(length)}
        for end in (a, e):
            for c in neigh[end]:
                if D[end][c] >= gain:  # the new edge alone costs what removal saves
                    break
                if c in seg:
                    continue
                for d in (tour[(pos[c] + 1) % n], tour[pos[c] - 1]):
                    keep, flip = D[c][a] + D[e][d], D[c][e] + D[a][d]
                    if d not in seg and gain - min(keep, flip) + D[c][d] > eps:
                        return _insert(tour, pa, length, c, d, flip < keep), (p, q, a, e, c, d)
    return None


def local_search(D: Matrix, neigh: list[list[int]], tour: list[int], active: Iterable[int],
                 eps: float, max_seg: int) -> list[int]:  # fmt: skip
    """2-opt + Or-opt from the ``active`` cities until no candidate move improves."""
    n = len(tour)
    pos = [0] * n
    for k, c in enumerate(tour):
        pos[c] = k
    queue = list(dict.fromkeys(active))
    queued = set(queue)
    while queue:
        a = queue.pop()
        queued.discard(a)
        move = _two_opt(D, neigh, tour, pos, a, eps) or _or_opt(D, neigh, tour, pos, a, eps,
                                                                max_seg)  # fmt: skip
        if move is None:
            continue
        tour = move[0]
        for k, c in enumerate(tour):
            pos[c] = k
        fresh = [c for c in move[1] if c not in queued]
        queue.extend(fresh)
        queued.update(fresh)
    return tour


def _kick(tour: list[int], rng: random.Random, span: int) -> _Move:
    """Segment-local double bridge: two adjacent segments of 1..span cities swap places."""
    n = len(tour)
    k = rng.randrange(n)
    r = tour[k:] + tour[:k]
    a, b = rng.randint(1, span), rng.randint(1, span)
    touched = (r[0], r[1], r[a], r[a + 1], r[a + b], r[(a + b + 1) % n])
    return r[:1] + r[1 + a : 1 + a + b] + r[1 : 1 + a] + r[1 + a + b :], touched


def ils(D: Matrix, neigh: list[list[int]], start: list[int] | None, *, seed: int, kicks: int,
        deadline: float, eps: float, max_seg: int, span: int) -> tuple[list[int], int, str]:  # fmt: skip
    """Iterated local search from ``start`` (None: nearest neighbour from a seeded random city):
    ``(tour, kicks done, what stopped it)``."""
    rng = random.Random(seed)
    n = len(D)
    if start is None:
        start = nearest_neighbour(D, rng.randrange(n))
    span = max(1, min(span, (n - 2) // 2))
    tour = local_search(D, neigh, list(start), range(n), eps, max_seg)
    best = tour_length(D, tour)
    for done in range(kicks):
        if done % 16 == 0 and time.perf_counter() >= deadline:
            return tour, done, "time_limit"
        cand, touched = _kick(tour, rng, span)
        cand = local_search(D, neigh, cand, touched, eps, max_seg)
        length = tour_length(D, cand)
        if length <= best:
            tour, best = cand, length
    return tour, kicks, "kick_budget"
