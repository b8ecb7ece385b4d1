"""1-D slab response to a :class:`~thermal.heating.Heating`, exact in the Laplace domain.

The slab (diffusion time ``tau = L^2 / alpha``, Biot number ``Bi = h L / k`` on both faces,
heated on the front) has the normalised front-face transform, with ``r = sqrt(p tau)``::

    F(p) = tau (cosh r + (Bi / r) sinh r) / (r sinh r + 2 Bi cosh r + (Bi^2 / r) sinh r)

(``Bi = 0``: ``tau coth(r) / r``, whose final value is 1: the rise is in units of the adiabatic
rise ``Q / (rho c L)``). A flash is ``F``, a square pulse of length ``tp`` the difference of
two step responses ``L^-1[F / p] / tp`` (no delay factors in a transform), a step ``L^-1[F/p]``
(in units of ``q tau / (rho c L)``), and a lag multiplies every transform by ``1 / (1 + lag p)``.
The inversion is :func:`thermal.quadrupole.invert_laplace` (~1e-13 relative on this transform).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from thermal.errors import AnalysisError
from thermal.heating import Heating
from thermal.quadrupole import invert_laplace

__all__ = ["SlabForward", "reference_forward", "slab_forward", "slab_response", "slab_transform"]

# forward(thickness_m, times_s since the heating start) -> (n,) rise (any scale).
SlabForward = Callable[[float, np.ndarray], np.ndarray]


def slab_transform(p: np.ndarray, diffusion_time_s: float, biot: float = 0.0) -> np.ndarray:
    """``F(p)`` of the module docstring, overflow-free (every term scaled by ``exp(-r)``)."""
    r = np.sqrt(p * diffusion_time_s)
    e = np.exp(-2.0 * r)
    ch, sh = 0.5 * (1.0 + e), 0.5 * (1.0 - e)
    if biot == 0.0:
        return np.asarray(diffusion_time_s * ch / (r * sh))
    num = ch + biot / r * sh
    den = r * sh + 2.0 * biot * ch + biot**2 / r * sh
    return np.asarray(diffusion_time_s * num / den)


def slab_response(
    times_s: np.ndarray, diffusion_time_s: float, heating: Heating, biot: float = 0.0
) -> np.ndarray:
    """Front-face rise (n,) of the slab at ``times_s`` (s since the heating start).

    Units: the adiabatic rise of the absorbed energy (flash, pulse) or ``q tau / (rho c L)``
    (step); only the shape matters to the phase and the fits.
    """
    t = np.asarray(times_s, dtype=np.float64)
    lag = heating.lag_s

    def step(p: np.ndarray) -> np.ndarray:
        return slab_transform(p, diffusion_time_s, biot) / (p * (1.0 + lag * p))

    if heating.kind == "flash":
        return invert_laplace(
            lambda p: slab_transform(p, diffusion_time_s, biot) / (1.0 + lag * p), t
        )
    tp = heating.pulse_s
    if heating.kind == "step" and (heating.duration_s is None or tp >= float(t.max(initial=0))):
        return invert_laplace(step, t)
    g = invert_laplace(step, np.concatenate([t, t - tp]))
    out = g[: t.size] - g[t.size :]
    return out / tp if heating.kind == "pulse" else out


def slab_forward(diffusivity_m2s: float, heating: Heating, biot: float = 0.0) -> SlabForward:
    """Forward model ``(thickness_m, times_s) -> rise`` of a slab of this material."""

    def forward(thickness_m: float, times_s: np.ndarray) -> np.ndarray:
        return slab_response(times_s, thickness_m**2 / diffusivity_m2s, heating, biot)

    return forward


def _impedance_ratio(p: np.ndarray, tau_l_s: float, tau_ref_s: float | None) -> np.ndarray:
    """``Z_L(p) / Z_ref(p)`` of two slabs of one material (diffusion times ``tau``); a
    semi-infinite reference (``tau_ref_s`` None) has ``e_ref = 0``: ``coth(sqrt(p tau_L))``."""
    e_l = np.exp(-2.0 * np.sqrt(p * tau_l_s))
    e_ref = 0.0 if tau_ref_s is None else np.exp(-2.0 * np.sqrt(p * tau_ref_s))
    return np.asarray((1.0 + e_l) * (1.0 - e_ref) / ((1.0 - e_l) * (1.0 + e_ref)))


def reference_forward(
    times_s: np.ndarray,
    reference_rise: np.ndarray,
    diffusivity_m2s: float,
    reference_thickness_m: float | None,
) -> SlabForward:
    """Forward model that takes the sound reference's own curve as the input.

    The reference (an adiabatic slab of known ``reference_thickness_m``, or None: a
    semi-infinite body, a wall whose rear the record never reaches) and a wall of
    thickness L see the same flux q, so ``T_L = T_ref * L^-1[Z_L / Z_ref]``: whatever the
    lamp did (warm-up, lag, a flux that drifts over a long step) is taken from the data
    instead of being modelled. The convolution runs over the increments of ``T_ref`` with
    the step response of ``Z_L / Z_ref`` (which is 1 at t = 0+: the surfaces agree at first).

    Parameters
    ----------
    times_s : ndarray, shape (n,)
        Uniform window times since the heating start, s; the forward only accepts these.
    reference_rise : ndarray, shape (n,)
        Rise of the sound reference over the window, K.
    """
    t = np.asarray(times_s, dtype=np.float64)
    increments = np.diff(np.asarray(reference_rise, dtype=np.float64), prepend=0.0)
    lags = t - t[0]
    tau_ref = None if reference_thickness_m is None else reference_thickness_m**2 / diffusivity_m2s

    # The fit, the reach test and the adequacy check ask for the same walls: each curve once.
    curves: dict[float, np.ndarray] = {}

    def forward(thickness_m: float, times: np.ndarray) -> np.ndarray:
        if times is not times_s and (times.shape != t.shape or not np.allclose(times, t)):
            raise AnalysisError("reference_forward is built for one window: pass its times_s")
        key = float(thickness_m)
        if key not in curves:
            tau_l = key**2 / diffusivity_m2s
            step = invert_laplace(lambda p: _impedance_ratio(p, tau_l, tau_ref) / p, lags)
            step[0] = 1.0
            curves[key] = np.asarray(np.convolve(increments, step)[: t.size])
            curves[key].setflags(write=False)
        return curves[key]

    return forward
