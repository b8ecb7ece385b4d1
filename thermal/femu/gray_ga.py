"""A Gray-coded genetic algorithm for box-bounded black-box minimisation.

Each parameter is an unsigned integer of ``bits`` bits mapped linearly onto its bounds; the
number of bits comes from the requested resolution (the largest step between two decoded
values): ``bits = ceil(log2(range / resolution + 1))``. Gray coding makes neighbouring integers
differ in one bit, so a single mutation can always step to the next value; plain binary has
Hamming cliffs (0111... -> 1000... needs every bit to flip), which stall a converged population.

One generation: tournament selection (size ``tournament``), two-point crossover with probability
``crossover_rate``, independent bit-flip mutation with probability ``mutation_rate`` per bit
(default 1 / n_bits: one flip per child on average, the classic rate), and elitism (the
``elite`` best survive unchanged). Evaluations go through a batch function, one call per
generation, so a caller can run them in parallel and cache them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from thermal.errors import ThermalError

__all__ = [
    "GAOptions",
    "GAResult",
    "GrayGAError",
    "binary_to_gray",
    "bits_for_resolution",
    "decode",
    "encode",
    "gray_ga_minimize",
    "gray_to_binary",
]

BatchFunction = Callable[[np.ndarray], np.ndarray]


class GrayGAError(ThermalError):
    """Bad bounds, resolution or GA options."""


@dataclass(frozen=True)
class GAOptions:
    """Settings of :func:`gray_ga_minimize`."""

    population: int = 40  # enough diversity for 2-6 parameters without wasting FE runs
    generations: int = 50
    tournament: int = 3  # mild selection pressure; 2 is too weak with elitism, 5+ too greedy
    crossover_rate: float = 0.9  # the textbook range 0.6-0.95
    mutation_rate: float | None = None  # None: 1 / n_bits (one flip per child on average)
    elite: int = 2  # keep the best two: monotone best-so-far without freezing the population
    encoding: Literal["gray", "binary"] = "gray"  # "binary" only to show the Hamming cliff
    stall_generations: int | None = None  # stop after this many generations without progress

    def __post_init__(self) -> None:
        if self.population < 4:
            raise GrayGAError(f"population must be >= 4; got {self.population}")
        if self.generations < 1:
            raise GrayGAError(f"generations must be >= 1; got {self.generations}")
        if not 2 <= self.tournament <= self.population:
            raise GrayGAError(f"tournament must be in 2..population; got {self.tournament}")
        if not 0.0 <= self.crossover_rate <= 1.0:
            raise GrayGAError(f"crossover_rate must be in [0, 1]; got {self.crossover_rate}")
        if self.mutation_rate is not None and not 0.0 < self.mutation_rate < 1.0:
            raise GrayGAError(f"mutation_rate must be in (0, 1); got {self.mutation_rate}")
        if not 0 <= self.elite < self.population:
            raise GrayGAError(f"elite must be in 0..population-1; got {self.elite}")
        if self.encoding not in ("gray", "binary"):
            raise GrayGAError(f"encoding must be 'gray' or 'binary'; got {self.encoding!r}")


@dataclass(frozen=True)
class GAResult:
    """Best point found, its value, evaluations made and the best value per generation."""

    x: np.ndarray  # (d,) in the caller's units
    fun: float
    n_evaluations: int  # batch-function rows evaluated (duplicates included)
    best_per_generation: np.ndarray  # (generations_run,)
    bits: tuple[int, ...]


def bits_for_resolution(bounds: np.ndarray, resolution: np.ndarray | float) -> tuple[int, ...]:
    """Bits per parameter so that the decoded step is at most ``resolution``.

    Parameters
    ----------
    bounds : ndarray, shape (d, 2)
        Lower and upper bound per parameter.
    resolution : float or ndarray, shape (d,)
        Largest allowed step between decoded values, in the parameter's unit (> 0).
    """
    b = _check_bounds(bounds)
    res = np.broadcast_to(np.asarray(resolution, dtype=np.float64), (b.shape[0],))
    if not np.all(np.isfinite(res) & (res > 0)):
        raise GrayGAError(f"resolution must be > 0 for every parameter; got {res.tolist()}")
    span = b[:, 1] - b[:, 0]
    bits = [max(1, math.ceil(math.log2(s / r + 1.0))) for s, r in zip(span, res, strict=True)]
    if max(bits) > 52:
        raise GrayGAError("resolution finer than 2^-52 of a range; use a coarser resolution")
    return tuple(bits)


def _check_bounds(bounds: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    b = np.asarray(bounds, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise GrayGAError(f"bounds must have shape (d, 2); got {b.shape}")
    if not np.all(np.isfinite(b)) or np.any(b[:, 1] <= b[:, 0]):
        raise GrayGAError(f"bounds must be finite with low < high; got {b.tolist()}")
    return b


def binary_to_gray(n: np.ndarray) -> np.ndarray:
    """Reflected Gray code of non-negative integers (int64 array)."""
    n = np.asarray(n, dtype=np.int64)
    return np.asarray(n ^ (n >> 1))


def gray_to_binary(g: np.ndarray) -> np.ndarray:
    """Inverse of :func:`binary_to_gray`."""
    n = np.asarray(g, dtype=np.int64).copy()
    shift = g >> 1
    while np.any(shift):
        n ^= shift
        shift = shift >> 1
    return n


def decode(
    chromosomes: np.ndarray, bounds: np.ndarray, bits: Sequence[int], encoding: str = "gray"
) -> np.ndarray:
    """Parameter values of bit strings.

    Parameters
    ----------
    chromosomes : ndarray, shape (n, sum(bits)), bool
        Most significant bit first within each parameter's field.

    Returns
    -------
    ndarray, shape (n, d), float64, in the bounds' units.
    """
    out = np.empty((chromosomes.shape[0], len(bits)))
    start = 0
    for j, nb in enumerate(bits):
        field = chromosomes[:, start : start + nb].astype(np.int64)
        weights = np.left_shift(np.int64(1), np.arange(nb - 1, -1, -1, dtype=np.int64))
        code = field @ weights
        value = gray_to_binary(code) if encoding == "gray" else code
        out[:, j] = bounds[j, 0] + value / float((1 << nb) - 1) * (bounds[j, 1] - bounds[j, 0])
        start += nb
    return out


def _tournament(fitness: np.ndarray, k: int, n: int, rng: np.random.Generator) -> np.ndarray:
    entrants = rng.integers(0, fitness.size, size=(n, k))
    return np.asarray(entrants[np.arange(n), np.argmin(fitness[entrants], axis=1)])


def _crossover(parents: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    children = parents.copy()
    n_bits = parents.shape[1]
    for i in range(0, parents.shape[0] - 1, 2):
        if n_bits > 1 and rng.random() < rate:
            a, b = np.sort(rng.choice(n_bits + 1, size=2, replace=False))
            children[i, a:b], children[i + 1, a:b] = parents[i + 1, a:b], parents[i, a:b]
    return children


def _evaluate(fn: BatchFunction, x: np.ndarray) -> np.ndarray:
    values = np.asarray(fn(x), dtype=np.float64).reshape(-1)
    if values.shape != (x.shape[0],):
        raise GrayGAError(f"the batch function returned {values.shape[0]} values for {x.shape[0]}")
    # A failed or undefined evaluation ranks last rather than poisoning the sort.
    return np.where(np.isfinite(values), values, np.inf)


def gray_ga_minimize(
    fn: BatchFunction,
    bounds: np.ndarray | Sequence[Sequence[float]],
    *,
    resolution: np.ndarray | float | None = None,
    options: GAOptions = GAOptions(),
    seed: int = 0,
    initial: np.ndarray | None = None,
) -> GAResult:
    """Minimise ``fn`` over a box with a Gray-coded GA.

    Parameters
    ----------
    fn : callable
        Batch function: ``fn(x)`` with x of shape (n, d) returns n values (NaN/inf = worst).
    bounds : array-like, shape (d, 2)
        Lower and upper bound per parameter, in the parameter's unit.
    resolution : float or ndarray (d,), optional
        Largest decoded step per parameter; default 1/1000 of each range (10 bits).
    options : GAOptions
        Population, generations and operator rates.
    seed : int
        Seeds the only random generator used: same inputs and seed give the same result.
    initial : ndarray, shape (m, d), optional
        Points encoded into the first population (the rest is random).
    """
    b = _check_bounds(bounds)
    res = (b[:, 1] - b[:, 0]) / 1000.0 if resolution is None else resolution
    bits = bits_for_resolution(b, res)
    n_bits = sum(bits)
    rng = np.random.default_rng(seed)
    pop = rng.random((options.population, n_bits)) < 0.5
    if initial is not None:
        seeds = encode(np.atleast_2d(initial)[: options.population], b, bits, options.encoding)
        pop[: seeds.shape[0]] = seeds
    p_mut = options.mutation_rate if options.mutation_rate is not None else 1.0 / n_bits
    x = decode(pop, b, bits, options.encoding)
    fit = _evaluate(fn, x)
    n_eval = x.shape[0]
    history = [float(fit.min())]
    stall = 0
    for _ in range(options.generations - 1):
        pop, fit, n_new = _generation(fn, pop, fit, (b, bits), p_mut, options, rng)
        n_eval += n_new
        best = float(fit.min())
        stall = stall + 1 if best >= history[-1] else 0
        history.append(best)
        if options.stall_generations is not None and stall >= options.stall_generations:
            break
    i = int(np.argmin(fit))
    return GAResult(
        x=decode(pop[i : i + 1], b, bits, options.encoding)[0],
        fun=float(fit[i]),
        n_evaluations=n_eval,
        best_per_generation=np.asarray(history),
        bits=bits,
    )


def _generation(
    fn: BatchFunction,
    pop: np.ndarray,
    fit: np.ndarray,
    code: tuple[np.ndarray, tuple[int, ...]],
    p_mut: float,
    options: GAOptions,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, int]:
    """One generation: elitism, tournament, crossover, mutation; (population, fitness,
    evaluations spent). ``code`` is the (bounds, bits per parameter) of the chromosome."""
    b, bits = code
    order = np.argsort(fit, kind="stable")
    elite = pop[order[: options.elite]]
    n_child = options.population - options.elite
    parents = pop[_tournament(fit, options.tournament, n_child + (n_child % 2), rng)]
    children = _crossover(parents, options.crossover_rate, rng)[:n_child]
    children ^= rng.random(children.shape) < p_mut
    xc = decode(children, b, bits, options.encoding)
    fc = _evaluate(fn, xc)
    pop = np.concatenate([elite, children])
    fit = np.concatenate([fit[order[: options.elite]], fc])
    return pop, fit, int(xc.shape[0])


def encode(x: np.ndarray, bounds: np.ndarray, bits: Sequence[int], encoding: str) -> np.ndarray:
    """Bit strings (n, sum(bits)) of points x (n, d), rounded to the nearest code."""
    fields = []
    for j, nb in enumerate(bits):
        top = (1 << nb) - 1
        frac = (np.clip(x[:, j], bounds[j, 0], bounds[j, 1]) - bounds[j, 0]) / (
            bounds[j, 1] - bounds[j, 0]
        )
        value = np.rint(frac * top).astype(np.int64)
        code = binary_to_gray(value) if encoding == "gray" else value
        shifts = np.arange(nb - 1, -1, -1, dtype=np.int64)
        fields.append(((code[:, None] >> shifts) & 1).astype(bool))
    return np.concatenate(fields, axis=1)
