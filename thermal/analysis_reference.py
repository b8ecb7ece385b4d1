"""The sound reference of :func:`thermal.analysis.analyse`: a typed nominal, or semi-infinite.

``--nominal-thickness-m`` makes the sound area's curve the model's input
(:func:`thermal.slab.reference_forward`): the lamp's real time course is taken from the
data. Without a nominal, a step heated to the end of the record is treated the same way
when the stated step does not describe the sound curve itself, the sound wall then taken
as *semi-infinite*:

- The stated step's slab, at its best wall, misses the curve by more than ``--max-misfit``:
  the flux the sound area saw is not the stated one, so the plain model's walls mean
  nothing (it refuses every Plexiglas pixel, 9 % misfit). On the Plexiglas curve the miss is
  7.5 %, mostly the first seconds (the lamp warms up: the early rise lags a step's by up to
  40 %), and its rise grows as t^0.62 over the record, not as a semi-infinite body's t^0.5.
  A drift alone need not be refused: a thinner wall's rear mimics it (a flux doubling over
  the record: 1.6 %), and that case keeps the plain model.
- With the flux unknown, the sound curve cannot tell its own rear wall from a drift of the
  lamp (measured on the Plexiglas curve: a 1.3 mm wall under a decaying flux and a
  semi-infinite body under a flux growing as t^0.12 both fit within 0.2 %), so the wall the
  record could not reach is the only assumption left: the sound wall at least
  ``sqrt(4 alpha t_end)`` thick, the thickest wall a record resolves
  (:func:`thermal.analysis_maps.beyond_window`). Any sound wall that thick gives the same
  depths within ~1 % (measured on the Plexiglas record: a 5 mm reference and a semi-infinite
  one give 1.138 / 1.965 / 3.247 and 1.138 / 1.967 / 3.261 mm, a 4 mm one 1.134 / 1.950 /
  3.176 mm); the result states the assumption (``semi_infinite_reference_m``).
- The one check the curve allows: its log-log slope over the record's last octave stays
  below ``MAX_LATE_SLOPE`` (0.75, halfway between a semi-infinite body's 0.5 and the 1 an
  adiabatic slab tends to once its rear shows, under a constant flux; a priori). The
  Plexiglas curve's is 0.63. Measured on exact 1-D slabs under a lamp warming up over
  1.5 s: a 2 mm sound wall reads 0.77 (0.93 if the flux also grows by 1 %/s) and is refused
  (the plain model is kept); a 2.5 mm one reads 0.68 and passes, and its holes would read
  too deep (against a 3 mm sound wall the Plexiglas holes read 1.11 / 1.86 / 2.75 mm, against
  a semi-infinite one 1.14 / 1.97 / 3.26): a weak check, which a typed
  ``--nominal-thickness-m`` replaces.

A stated step that does describe the sound curve (a simulation, a lamp that is a step) keeps
the plain model, whose rear wall, when the record shows it, is a measurement.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from thermal.analysis_maps import MAX_WINDOWS
from thermal.analysis_options import Material
from thermal.errors import AnalysisError
from thermal.heating import Heating
from thermal.nominal_check import check_nominal
from thermal.slab import reference_forward
from thermal.thickness import Forward

__all__ = [
    "MAX_LATE_SLOPE",
    "late_slope",
    "nominal_reference",
    "semi_infinite_reference",
    "stated_misfit",
]

# Walls of the stated step's check (log-spaced over the table), and a plate thick enough to be
# semi-infinite for any record shorter than an hour.
_CHECK_WALLS = 48
_SEMI_INFINITE_M = 50e-3
MAX_LATE_SLOPE = 0.75


def late_slope(times_s: np.ndarray, curve: np.ndarray) -> float:
    """Least-squares slope of ln T on ln t over the last octave [t_end / 2, t_end] of the
    ``curve`` (n,) K at ``times_s`` (n,) s since the heating start (frames with T > 0)."""
    t = np.asarray(times_s, dtype=np.float64)
    y = np.asarray(curve, dtype=np.float64)
    use = (t >= 0.5 * t[-1]) & (t > 0) & (y > 0)
    if use.sum() < 3:
        return float("nan")
    return float(np.polyfit(np.log(t[use]), np.log(y[use]), 1)[0])


def stated_misfit(
    times_s: np.ndarray, curve: np.ndarray, forward: Forward, grid_min_m: float, grid_max_m: float
) -> float:
    """Smallest rms(T / (A g_L) - 1) of the sound ``curve`` (n,) K over the walls L of the
    table and a semi-infinite one, ``A`` = mean(T / g_L): the adequacy check's per-pixel
    misfit, over the frames where the model has risen (g > 0)."""
    walls = (*np.geomspace(grid_min_m, grid_max_m, _CHECK_WALLS), _SEMI_INFINITE_M)
    t = np.asarray(times_s, dtype=np.float64)
    obs = np.asarray(curve, dtype=np.float64)
    best = np.inf
    for wall in walls:
        g = np.asarray(forward(float(wall), t), dtype=np.float64)
        use = g > 1e-12 * max(float(g.max(initial=0.0)), 1e-300)
        if use.sum() < 3:
            continue
        ratio = obs[use] / g[use]
        amp = float(np.mean(ratio))
        if amp > 0:
            best = min(best, float(np.sqrt(np.mean((ratio / amp - 1.0) ** 2))))
    return best


def semi_infinite_reference(
    times_s: np.ndarray,
    curve: np.ndarray,
    heating: Heating,
    material: Material,
    grid_m: tuple[float, float],
    max_misfit: float,
) -> tuple[Material, Forward] | None:
    """The semi-infinite sound reference of the module docstring, or None (keep the plain
    model): a step heated to the end whose stated slab misses the sound ``curve`` (n,) K and
    whose late slope stays below ``MAX_LATE_SLOPE``."""
    if material.model != "slab" or not heating.heats_to_the_end:
        return None
    plain = material.forward(heating)
    if stated_misfit(times_s, curve, plain, *grid_m) <= max_misfit:
        return None
    if not late_slope(times_s, curve) < MAX_LATE_SLOPE:  # the sound wall's rear may show
        return None
    alpha = material.diffusivity_m2s
    reach = float(np.sqrt(MAX_WINDOWS * alpha * float(times_s[-1])))
    relative = replace(
        material, model="slab_relative_to_reference", semi_infinite_reference_m=reach
    )
    return relative, reference_forward(times_s, curve, alpha, None)


def nominal_reference(
    times_s: np.ndarray,
    curve: np.ndarray,
    heating: Heating,
    material: Material,
    nominal_m: float,
    max_misfit: float,
) -> tuple[Material, Forward]:
    """The sound ``curve`` (n,) K as the input of a slab of the typed nominal, once the
    nominal is checked against it (thermal.nominal_check).

    Raises
    ------
    AnalysisError
        No slab (--diffusivity-m2s), or a nominal the curve refutes.
    """
    if material.model != "slab":
        raise AnalysisError(
            "--nominal-thickness-m without --fit-material makes the sound area's curve the "
            "model's input; it needs the slab (--diffusivity-m2s)"
        )
    alpha = material.diffusivity_m2s
    check = check_nominal(times_s, curve, heating, nominal_m, alpha, max_misfit)
    if not check.consistent:
        raise AnalysisError(check.message(nominal_m, alpha))
    forward = reference_forward(times_s, curve, alpha, nominal_m)
    return replace(material, model="slab_relative_to_reference"), forward
