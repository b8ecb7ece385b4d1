"""FE runs in batches through an injected executor, cached by their inputs.

The optimisers never call the expensive function directly: they hand a batch of points to
:class:`BatchEvaluator`, which drops the points already run (cache keyed by the exact float64
inputs), submits the rest in one ``executor.map`` (order preserved, so results never depend on
which worker finished first) and appends every new run to the history in submission order.
With a deterministic function the whole optimisation is therefore identical on any executor.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol

import numpy as np

from thermal.errors import ThermalError

__all__ = [
    "BatchEvaluator",
    "BudgetExhausted",
    "Evaluation",
    "FERun",
    "objective_of",
]


class BudgetExhausted(ThermalError):
    """Raised inside an optimiser when the FE budget is spent (caught by the optimiser)."""


@dataclass(frozen=True)
class Evaluation:
    """What an FE function returns when it has more to say than one number.

    ``residual`` (m,) is the signed misfit; the objective is its Euclidean norm (for m = 1,
    ``|residual|``). ``info`` holds scalar by-products (thickness found, peak rise, ...).
    """

    residual: np.ndarray
    info: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "residual", np.atleast_1d(np.asarray(self.residual, float)))
        # A plain dict: the evaluation travels back from worker processes (mappingproxy
        # does not pickle).
        object.__setattr__(self, "info", dict(self.info))


def objective_of(residual: np.ndarray) -> float:
    """Euclidean norm of a residual (NaN/inf -> inf: a failed run ranks last)."""
    r = np.asarray(residual, dtype=np.float64)
    value = float(np.sqrt(np.sum(r * r)))
    return value if math.isfinite(value) else math.inf


@dataclass(frozen=True)
class FERun:
    """One FE run: index in the history, inputs (d,), objective, residual (m,), info."""

    index: int
    x: np.ndarray
    objective: float
    residual: np.ndarray | None
    info: Mapping[str, float]
    batch: int


class FEFunction(Protocol):
    def __call__(self, x: np.ndarray, /) -> float | np.ndarray | Evaluation: ...


def _normalise(value: float | np.ndarray | Evaluation) -> tuple[float, np.ndarray | None, dict]:
    if isinstance(value, Evaluation):
        return objective_of(value.residual), value.residual, dict(value.info)
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        v = float(arr)
        return (v if math.isfinite(v) else math.inf), None, {}
    return objective_of(arr), arr.reshape(-1), {}


class BatchEvaluator:
    """Cached, budgeted batch evaluation of an FE function.

    Parameters
    ----------
    fn : callable
        ``fn(x)`` with x (d,) float64 returning a float (objective), an ndarray (residual) or an
        :class:`Evaluation`. Must be picklable when ``executor`` runs in other processes.
    budget : int
        Largest number of distinct FE runs.
    executor : concurrent.futures.Executor, optional
        Runs each batch (``map``); None runs them in this process.
    on_batch : callable, optional
        ``on_batch(n_batches, n_runs, best_objective)`` after every batch (progress, cancel).
    """

    def __init__(
        self,
        fn: FEFunction,
        budget: int,
        executor: Executor | None = None,
        on_batch: Callable[[int, int, float], None] | None = None,
    ) -> None:
        if budget < 1:
            raise ThermalError(f"budget must be >= 1 FE run; got {budget}")
        self.fn = fn
        self.budget = int(budget)
        self.executor = executor
        self.on_batch = on_batch
        self.runs: list[FERun] = []
        self._cache: dict[bytes, int] = {}
        self.n_batches = 0

    @staticmethod
    def _key(x: np.ndarray) -> bytes:
        return np.ascontiguousarray(x, dtype=np.float64).tobytes()

    @property
    def remaining(self) -> int:
        return self.budget - len(self.runs)

    @property
    def best(self) -> FERun:
        return min(self.runs, key=lambda r: (r.objective, r.index))

    def lookup(self, x: np.ndarray) -> FERun | None:
        i = self._cache.get(self._key(x))
        return None if i is None else self.runs[i]

    def evaluate(self, points: np.ndarray) -> list[FERun]:
        """Run the new points of ``points`` (n, d) as one batch; return a run per row.

        Points beyond the remaining budget are not run: the list then stops early (the caller
        sees fewer runs than rows) and :attr:`remaining` is 0.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        new: list[np.ndarray] = []
        seen: set[bytes] = set()
        for x in pts:
            k = self._key(x)
            if k not in self._cache and k not in seen and len(new) < self.remaining:
                new.append(x.copy())
                seen.add(k)
        if new:
            if self.executor is None:
                values = [self.fn(x) for x in new]
            else:
                values = list(self.executor.map(self.fn, new))
            for x, value in zip(new, values, strict=True):
                obj, res, info = _normalise(value)
                run = FERun(len(self.runs), x, obj, res, MappingProxyType(info), self.n_batches)
                self._cache[self._key(x)] = run.index
                self.runs.append(run)
            self.n_batches += 1
            if self.on_batch is not None:
                self.on_batch(self.n_batches, len(self.runs), self.best.objective)
        out = []
        for x in pts:
            i = self._cache.get(self._key(x))
            if i is None:
                break
            out.append(self.runs[i])
        return out

    def batch_objective(self, points: np.ndarray) -> np.ndarray:
        """Objectives of ``points`` (n, d) for the GA; raises BudgetExhausted when short."""
        runs = self.evaluate(points)
        if len(runs) < np.atleast_2d(points).shape[0]:
            raise BudgetExhausted(f"FE budget of {self.budget} runs spent")
        return np.array([r.objective for r in runs])
