"""Fit of the 1-D slab's free parameters on a sound reference curve (material updating).

The parameters are those :func:`thermal.slab.slab_response` takes: the diffusion time
``tau = L^2 / alpha`` (a 1-D record identifies tau only, never L and alpha apart: give one to
get the other), the Biot number of the losses and the lag of the absorbed flux. The amplitude
(absorbed energy / volumetric heat) enters linearly and is solved in closed form inside the
misfit, so the minimiser only sees the nonlinear parameters.

Reuse (FEMU material updating): :func:`slab_misfit` is pure (parameters in, residual vector
out) and :func:`fit_slab` takes any ``minimize(residual, x0, lower, upper) -> x``, e.g. an
adaptive-response-surface optimiser; the default is :func:`least_squares_minimize` (scipy's
trust-region reflective least squares). Parameters are optimised in log space (all positive,
spanning decades).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from thermal.errors import AnalysisError
from thermal.heating import Heating
from thermal.slab import slab_response

__all__ = [
    "FIT_PARAMETERS",
    "Minimize",
    "SlabFit",
    "SlabParameters",
    "fit_slab",
    "least_squares_minimize",
    "slab_misfit",
]

FIT_PARAMETERS = ("diffusion_time_s", "biot", "lag_s")

# Log-space bounds: tau from 1 ms to ~3 h, Bi up to 10 (thin walls in still air are ~1e-3),
# lags up to 30 s; the lower bounds keep the logarithm finite (1e-6: indistinguishable from 0).
_BOUNDS = {"diffusion_time_s": (1e-3, 1e4), "biot": (1e-6, 10.0), "lag_s": (1e-6, 30.0)}

# minimize(residual, x0, lower, upper) -> x; residual maps (k,) parameters to (n,) residuals.
Minimize = Callable[
    [Callable[[np.ndarray], np.ndarray], np.ndarray, np.ndarray, np.ndarray], np.ndarray
]


@dataclass(frozen=True)
class SlabParameters:
    """Nonlinear parameters of the slab model (see the module docstring)."""

    diffusion_time_s: float
    biot: float = 0.0
    lag_s: float = 0.0


@dataclass(frozen=True)
class SlabFit:
    """Result of :func:`fit_slab`: parameters, amplitude and rms relative misfit."""

    parameters: SlabParameters
    amplitude: float
    misfit: float
    free: tuple[str, ...]


def _model(times_s: np.ndarray, params: SlabParameters, heating: Heating) -> np.ndarray:
    return slab_response(
        times_s, params.diffusion_time_s, replace(heating, lag_s=params.lag_s), params.biot
    )


def _with(params: SlabParameters, names: tuple[str, ...], values: np.ndarray) -> SlabParameters:
    return replace(params, **{n: float(v) for n, v in zip(names, values, strict=True)})


def slab_misfit(
    values: np.ndarray,
    names: tuple[str, ...],
    fixed: SlabParameters,
    times_s: np.ndarray,
    observed: np.ndarray,
    heating: Heating,
) -> np.ndarray:
    """Relative residual (n,) of ``observed`` against the scaled slab curve, sample by sample.

    ``observed / g`` is the amplitude wherever the model holds; its relative spread is the
    residual (as in :mod:`thermal.adequacy`), so the late frames, where losses show, weigh as
    much as the peak. ``observed`` must not cross zero (a rise above the cold frames).

    Parameters
    ----------
    values : ndarray, shape (k,)
        Values of the parameters ``names`` (others from ``fixed``).
    times_s : ndarray, shape (n,)
        Times since the heating start, s.
    observed : ndarray, shape (n,)
        Rise of the reference area, K.
    """
    g = _model(times_s, _with(fixed, names, values), heating)
    ratio = observed / np.where(np.abs(g) > 1e-300, g, 1e-300)
    a = float(np.mean(ratio))
    return np.asarray((ratio / a - 1.0) / np.sqrt(observed.size))


def least_squares_minimize(
    residual: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """Default minimiser: scipy trust-region reflective least squares within the bounds."""
    return np.asarray(least_squares(residual, x0, bounds=(lower, upper), x_scale=1.0).x)


# Starting points tried per parameter (factors on the initial value, or absolute values): a
# weak loss barely moves the curve, so a local search started at Bi = 1e-3 never finds 0.2.
_STARTS = {"diffusion_time_s": (0.5, 1.0, 2.0), "biot": (1e-3, 0.03, 0.3), "lag_s": (1.0,)}


def _best_start(
    residual: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    free: tuple[str, ...],
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """The lowest-cost point of a small grid around ``x0`` (log space, within the bounds)."""
    axes = []
    for i, name in enumerate(free):
        if name == "biot":
            axes.append(np.log(np.asarray(_STARTS[name])))
        else:
            axes.append(x0[i] + np.log(np.asarray(_STARTS[name])))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(free))
    grid = np.clip(grid, lower, upper)
    costs = [float(np.sum(residual(x) ** 2)) for x in grid]
    return np.asarray(grid[int(np.argmin(costs))])


def fit_slab(
    times_s: np.ndarray,
    observed: np.ndarray,
    heating: Heating,
    initial: SlabParameters,
    *,
    free: tuple[str, ...] = ("diffusion_time_s", "biot"),
    minimize: Minimize = least_squares_minimize,
) -> SlabFit:
    """Fit the ``free`` parameters of the slab on ``observed`` (n,) K at ``times_s`` (n,) s.

    Raises
    ------
    AnalysisError
        Unknown parameter names or a curve with no rise.
    """
    unknown = set(free) - set(FIT_PARAMETERS)
    if unknown or not free:
        raise AnalysisError(f"fit parameters must be among {FIT_PARAMETERS}; got {free}")
    obs = np.asarray(observed, dtype=np.float64)
    if not np.any(obs > 0):
        raise AnalysisError("the reference curve never rises: nothing to fit the material on")
    lower = np.log([_BOUNDS[n][0] for n in free])
    upper = np.log([_BOUNDS[n][1] for n in free])
    x0 = np.clip(np.log([max(getattr(initial, n), _BOUNDS[n][0] * 10) for n in free]), lower, upper)

    def residual(x: np.ndarray) -> np.ndarray:
        return slab_misfit(np.exp(x), free, initial, times_s, obs, heating)

    x = minimize(residual, _best_start(residual, x0, free, lower, upper), lower, upper)
    params = _with(initial, free, np.exp(x))
    g = _model(times_s, params, heating)
    ratio = obs / np.where(np.abs(g) > 1e-300, g, 1e-300)
    amp = float(np.mean(ratio))
    misfit = float(np.sqrt(np.mean((ratio / amp - 1.0) ** 2)))
    return SlabFit(params, amp, misfit, tuple(free))
