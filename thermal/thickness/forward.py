"""Forward models of the thickness methods and their phase through the analysis PPT.

A forward model is ``forward(thickness_m, times_s) -> rise`` (times since the heating start);
any scale, since only phases and amplitude-free fits use it. :func:`thermal.slab.slab_forward`
(a slab driven by the record's :class:`~thermal.heating.Heating`, optional losses) is the
default; the paper's laminate runs through :func:`quadrupole_forward`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from thermal.boundary import Boundary
from thermal.errors import AnalysisError
from thermal.excitation import Excitation
from thermal.laminate import Laminate
from thermal.ppt import PPTOptions, PPTResult, ppt
from thermal.quadrupole import front_face_rise
from thermal.thickness.curve_cache import memoised, times_key

__all__ = [
    "Forward",
    "adiabatic_slab_forward",
    "forward_curve",
    "model_phase",
    "ppt_freqs",
    "quadrupole_forward",
    "reference_phase",
    "semi_infinite_forward",
    "semi_infinite_phase",
    "wrap_phase",
]

# forward(thickness_m, times_s since the heating start) -> (n,) rise in K (any scale).
Forward = Callable[[float, np.ndarray], np.ndarray]

_TWO_PI = 2.0 * np.pi


def _pulse_integral(times_s: np.ndarray, pulse_s: float, fn: Callable[[np.ndarray], Any]) -> Any:
    """Square pulse response from the step response ``fn``: fn(t) - fn(t - pulse) for t > pulse."""
    t = np.asarray(times_s, dtype=np.float64)
    late = np.clip(t - pulse_s, 0.0, None)
    return fn(np.clip(t, 0.0, None)) - fn(late)


def semi_infinite_forward(pulse_s: float) -> Forward:
    """Semi-infinite body, square pulse of ``pulse_s`` (shape only: sqrt(t) - sqrt(t - tau))."""
    return lambda _thickness, times: _pulse_integral(times, pulse_s, np.sqrt)


def adiabatic_slab_forward(
    diffusivity_m2s: float, pulse_s: float, rise_k: float = 1.0, max_terms: int = 4000
) -> Forward:
    """Adiabatic slab (front face, square pulse), the classic cosine series.

    ``rise_k`` is the final (adiabatic) rise in K. The step response per unit of it, in units of
    ``1/a = L^2 / (pi^2 alpha)``, is ``F(u) = u + (2/a) (pi^2/6 - sum exp(-n^2 a u) / n^2)``
    (the constant is the sum of ``1/n^2``), truncated where ``exp(-n^2 a u_min) < 1e-16``;
    early times use the semi-infinite limit.
    """

    def forward(thickness_m: float, times_s: np.ndarray) -> np.ndarray:
        a = np.pi**2 * diffusivity_m2s / thickness_m**2

        def step(u: np.ndarray) -> np.ndarray:
            out = np.zeros_like(u)
            # Early times (a u < 0.05, t < 0.005 L^2/alpha): the semi-infinite response
            # 2 sqrt(pi u / a) is exact up to exp(-pi^2 / (a u)) ~ 1e-86, and the series
            # would need thousands of terms there.
            early = (u > 0) & (a * u < 0.05)
            out[early] = 2.0 * np.sqrt(np.pi * u[early] / a)
            late = a * u >= 0.05
            if late.any():
                n_max = int(np.clip(np.ceil(np.sqrt(37.0 / (a * u[late].min()))), 50, max_terms))
                n2 = np.arange(1, n_max + 1, dtype=np.float64) ** 2
                tail = (np.exp(-np.outer(u[late], n2) * a) / n2).sum(axis=1)
                out[late] = u[late] + 2.0 / a * (np.pi**2 / 6.0 - tail)
            return out

        return np.asarray(rise_k / pulse_s * _pulse_integral(times_s, pulse_s, step))

    return forward


def quadrupole_forward(laminate: Laminate, excitation: Excitation, boundary: Boundary) -> Forward:
    """C's exact 1-D quadrupole model, thickness via ``laminate.with_thickness``.

    Times passed in are since the heating start; the model's clock starts at
    ``excitation.start_s``.
    """
    start = float(excitation.start_s)

    def forward(thickness_m: float, times_s: np.ndarray) -> np.ndarray:
        lam = laminate.with_thickness(float(thickness_m))
        return np.asarray(front_face_rise(lam, excitation, boundary, np.asarray(times_s) + start))

    return forward


def forward_curve(forward: Forward, thickness_m: float, times_s: np.ndarray) -> np.ndarray:
    """``forward(thickness_m, times_s)`` as float64 (n,), memoised across records
    (:mod:`thermal.thickness.curve_cache`; read-only)."""
    z = float(thickness_m)
    return memoised(
        ("curve", forward, z, times_key(times_s)),
        lambda: np.asarray(forward(z, times_s), dtype=np.float64),
    )


def model_phase(
    forward: Forward, thickness_m: float, times_s: np.ndarray, dt_s: float, options: PPTOptions
) -> np.ndarray:
    """Phase spectrum (n_freq,) of ``forward`` sampled at the window's ``times_s`` (memoised
    across records like :func:`forward_curve`; read-only)."""
    z = float(thickness_m)

    def phase() -> np.ndarray:
        curve = forward_curve(forward, z, times_s)
        return ppt(curve[:, None, None], dt_s, options).phase[:, 0, 0].astype(np.float64)

    return memoised(("phase", forward, z, times_key(times_s), float(dt_s), options), phase)


def semi_infinite_phase(
    times_s: np.ndarray, dt_s: float, pulse_s: float, options: PPTOptions | None = None
) -> np.ndarray:
    """Reference-free reference: PPT phase (n_freq,) of the semi-infinite response."""
    return model_phase(semi_infinite_forward(pulse_s), 1.0, times_s, dt_s, options or PPTOptions())


def reference_phase(result: PPTResult, box: tuple[int, int, int, int]) -> np.ndarray:
    """Median phase (n_freq,) over a sound area ``box = (x0, y0, x1, y1)`` (pixels, exclusive)."""
    x0, y0, x1, y1 = (int(v) for v in box)
    _, h, w = result.phase.shape
    if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h):
        raise AnalysisError(
            f"reference box {box} must satisfy 0 <= x0 < x1 <= {w} and 0 <= y0 < y1 <= {h}"
        )
    box_phase = result.phase[:, y0:y1, x0:x1].reshape(result.phase.shape[0], -1)
    # Median about the first pixel, modulo 2 pi: phases near +-pi must not split the median.
    anchor = box_phase[:, :1].astype(np.float64)
    return np.asarray(anchor[:, 0] + np.median(wrap_phase(box_phase - anchor), axis=1))


def wrap_phase(phase_rad: np.ndarray) -> np.ndarray:
    """Phase (any shape) wrapped to (-pi, pi]: a window holding the heating rotates both phases
    by the pulse delay, so their difference must be taken modulo 2 pi."""
    # x - 2 pi round(x / 2 pi): the angle of exp(i x) without the complex round trip (the
    # same value to float round-off, ~10x faster on a record's (bins, pixels) contrast)
    x = np.asarray(phase_rad, dtype=np.float64)
    return np.asarray(x - _TWO_PI * np.rint(x * (1.0 / _TWO_PI)))


def ppt_freqs(n: int, dt_s: float, options: PPTOptions, n_freq: int) -> np.ndarray:
    """The PPT frequency axis for ``n`` samples (same rule as :func:`thermal.ppt.ppt`)."""
    n_fft = n * options.zero_pad_factor
    return np.arange(n_freq) / (n_fft * dt_s)
