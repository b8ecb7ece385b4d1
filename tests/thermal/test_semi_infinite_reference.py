"""Depths of a step heated to the end without a nominal thickness (thermal.analysis_reference).

Oracle: every pixel an exact 1-D adiabatic slab, front-face transform ``coth(r) / r`` times
the flux's transform, inverted numerically: a lamp that warms up with a time constant ``c``
and then drifts, ``q(t) = (1 - exp(-t / c)) (1 + b t)``, has ``Q(p) = 1 / p - 1 / (p + 1/c)
+ b (1 / p^2 - 1 / (p + 1/c)^2)``: a route independent of the analysis, which convolves the
sound area's sampled curve with the step response of ``Z_L / Z_ref``.
"""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.analysis import AnalysisOptionsModel
from thermal.analysis import analyse
from thermal.analysis_options import Material
from thermal.analysis_reference import MAX_LATE_SLOPE, late_slope, stated_misfit
from thermal.heating import Heating
from thermal.quadrupole import invert_laplace
from thermal.slab import reference_forward, slab_response, slab_transform
from thermal.thermogram import Thermogram

ALPHA = 1.1e-7  # PMMA, m^2/s
RATE = 5.0  # Hz
RECORD_S = 50.0
COLD = 5
SOUND_M = 5e-3  # 227 s diffusion time: the 50 s record never shows its rear wall
PATCHES = ((1e-3, slice(4, 12), slice(4, 12)), (2e-3, slice(4, 12), slice(28, 36)))


def _rise(wall_m: float, t: np.ndarray, lamp_s: float, drift_per_s: float) -> np.ndarray:
    """Front-face rise (units q0 / (rho c)) of an adiabatic wall under the lamp of the module
    docstring (``lamp_s`` 0: a step)."""
    tau = wall_m**2 / ALPHA

    def flux(p: np.ndarray) -> np.ndarray:
        q = 1.0 / p + drift_per_s / p**2
        if lamp_s > 0:
            q = q - 1.0 / (p + 1.0 / lamp_s) - drift_per_s / (p + 1.0 / lamp_s) ** 2
        return np.asarray(q)

    return invert_laplace(lambda p: slab_transform(p, tau) / wall_m * flux(p), t)


def _record(
    lamp_s: float, drift_per_s: float, noise_k: float = 0.02, sound_m: float = SOUND_M
) -> Thermogram:
    """A 16 x 40 px plate of ``sound_m`` (5 mm) with two 8 x 8 px patches of 1 and 2 mm
    ligament, every pixel 1-D (no lateral flow), heated from 1 s to the end; 20 mK white
    noise, seeded."""
    n = COLD + round(RECORD_S * RATE)
    times = np.arange(n) / RATE
    start = COLD / RATE
    walls = np.full((16, 40), sound_m)
    for wall, rows, cols in PATCHES:
        walls[rows, cols] = wall
    curves = {w: _rise(w, times - start, lamp_s, drift_per_s) for w in np.unique(walls)}
    scale = 30.0 / curves[sound_m][-1]  # ~30 K at the end, as the Plexiglas sample
    frames = np.stack([curves[w] for w in walls.ravel()], axis=1).reshape(n, *walls.shape)
    noise = np.random.default_rng(21).normal(0.0, noise_k, frames.shape)
    return Thermogram(295.0 + scale * frames + noise, times, "K", start, None, COLD)


def _patch_depths(thickness_m: np.ndarray) -> list[float]:
    return [float(np.nanmedian(thickness_m[rows, cols])) for _, rows, cols in PATCHES]


def test_semi_infinite_reference_is_the_wall_the_record_cannot_reach() -> None:
    # a wall under a constant step, against the analytic semi-infinite body 2 sqrt(alpha t/pi)
    t = np.arange(250) / RATE
    reference = 2.0 * np.sqrt(ALPHA * t / np.pi)  # units q / k
    fwd = reference_forward(t, reference, ALPHA, None)
    for wall in (1e-3, 2e-3, 3e-3):
        # slab_response's step is in units q / (rho c L): times alpha / L in units q / k
        exact = slab_response(t, wall**2 / ALPHA, Heating("step", 0.0, None)) * ALPHA / wall
        assert np.abs(fwd(wall, t) - exact).max() < 0.01 * exact.max()
    # a reference too thick for the record is the semi-infinite one (rear wall ~1e-3 of it)
    np.testing.assert_allclose(
        reference_forward(t, reference, ALPHA, 50e-3)(2e-3, t), fwd(2e-3, t), rtol=1e-6
    )


def test_stated_step_misfit_separates_a_drifting_lamp() -> None:
    t = np.arange(1, 250) / RATE
    plain = Material("slab", ALPHA).forward(Heating("step", 0.0, None))
    # the stated step describes a slab under a step (table walls are 9 % apart: < 1 %) ...
    assert stated_misfit(t, _rise(SOUND_M, t, 0.0, 0.0), plain, 0.15e-3, 10e-3) < 0.01
    # ... and misses one under a lamp that warms up over 1.5 s by far more than 2 %
    assert stated_misfit(t, _rise(SOUND_M, t, 1.5, 0.01), plain, 0.15e-3, 10e-3) > 0.05
    # a drift alone is no refusal: a thinner wall's rear mimics it (1.6 % for +100 %)
    assert stated_misfit(t, _rise(SOUND_M, t, 0.0, 0.02), plain, 0.15e-3, 10e-3) < 0.02


def test_depths_under_a_drifting_lamp_without_a_nominal() -> None:
    opts = AnalysisOptionsModel(excitation="step", diffusivity_m2s=ALPHA)
    result = analyse(_record(lamp_s=1.5, drift_per_s=0.005), opts)
    assert result.material.model == "slab_relative_to_reference"
    reach = result.material.semi_infinite_reference_m
    assert reach == pytest.approx(np.sqrt(4 * ALPHA * result.sequence.times_s[-1]))
    depths = _patch_depths(result.thickness.thickness_m)
    assert depths == pytest.approx([1e-3, 2e-3], rel=0.03), depths
    # the 5 mm plate is beyond the record's reach (4.7 mm): >= 95 % of it unresolved, the
    # held-out target [2 of 512 px "ok"; 83 "ok" at 2.7-3.9 mm before the reach test,
    # thermal.analysis_reach]
    sound = np.ones(result.thickness.flags.shape, dtype=bool)
    for _, rows, cols in PATCHES:
        sound[rows, cols] = False
    assert (result.thickness.flags[sound] == 0).mean() <= 0.05
    # both patches are defect regions with their depths, nothing else is [60 and 64 px;
    # 0.995 and 2.004 mm]
    regions = sorted(result.defects.regions, key=lambda r: r.centroid_px[0])
    assert len(regions) == 2, regions
    assert [r.depth_m for r in regions] == pytest.approx([1e-3, 2e-3], rel=0.03)


def test_a_sound_wall_whose_rear_shows_is_not_taken_as_semi_infinite() -> None:
    # a 2 mm sound plate under the warm-up lamp: the stated step misses its curve, but its
    # late log-log slope (0.77 > 0.75, thermal.analysis_reference.late_slope) says the record
    # may reach its rear, so the plain model is kept (and refuses the walls it misfits)
    record = _record(lamp_s=1.5, drift_per_s=0.0, sound_m=2e-3)
    t = record.times_s[COLD:] - record.times_s[COLD]
    assert late_slope(t, np.median(record.frames[COLD:], axis=(1, 2)) - 295.0) > MAX_LATE_SLOPE
    result = analyse(record, AnalysisOptionsModel(excitation="step", diffusivity_m2s=ALPHA))
    assert result.material.model == "slab"
    assert result.material.semi_infinite_reference_m is None


def test_a_true_step_keeps_the_plain_model() -> None:
    opts = AnalysisOptionsModel(excitation="step", diffusivity_m2s=ALPHA)
    result = analyse(_record(lamp_s=0.0, drift_per_s=0.0), opts)
    assert result.material.model == "slab"
    assert result.material.semi_infinite_reference_m is None
    depths = _patch_depths(result.thickness.thickness_m)
    assert depths == pytest.approx([1e-3, 2e-3], rel=0.03), depths


def _spot_step_plate(low: float, size: int = 32, pitch_m: float = 0.75e-3) -> Thermogram:
    """A uniform 5 mm plate (alpha 1.1e-7, isotropic, adiabatic faces) under a step whose
    irradiance is an off-centre Gaussian spot falling to ``low`` at the farthest pixel and
    whose lamp warms up over 1.5 s, by explicit 3-D finite differences written here (20 cells
    through the wall, the front face the first cell's centre); 5 cold frames, 50 s at 5 Hz,
    45 mK (the Plexiglas record's noise), seeded."""
    nz = 20
    dz = SOUND_M / nz
    dt_max = 0.9 / (2.0 * ALPHA * (2.0 / pitch_m**2 + 1.0 / dz**2))
    steps = int(np.ceil(1.0 / RATE / dt_max))
    dt = 1.0 / RATE / steps
    yy, xx = np.mgrid[0:size, 0:size] * pitch_m
    cx, cy = 0.3 * size * pitch_m, 0.35 * size * pitch_m
    r2 = (xx - cx) ** 2 + (yy - cy) ** 2
    irr = np.exp(-r2 / (2.0 * r2.max() / (2.0 * np.log(1.0 / low))))
    temp = np.zeros((nz, size, size))
    n = round(RECORD_S * RATE)
    out = np.zeros((COLD + n, size, size))
    for i in range(n):
        for k in range(steps):
            t = i / RATE + (k + 1) * dt
            # 1 K/s of front-cell heating at the spot's peak once the lamp is warm
            temp[0] += dt * (1.0 - np.exp(-t / 1.5)) * irr
            p = np.pad(temp, 1, mode="edge")
            lap = (p[2:, 1:-1, 1:-1] - 2 * temp + p[:-2, 1:-1, 1:-1]) / dz**2
            lap += (p[1:-1, 2:, 1:-1] - 2 * temp + p[1:-1, :-2, 1:-1]) / pitch_m**2
            lap += (p[1:-1, 1:-1, 2:] - 2 * temp + p[1:-1, 1:-1, :-2]) / pitch_m**2
            temp = temp + ALPHA * dt * lap
        out[COLD + i] = temp[0]
    scale = 30.0 / float(np.median(out[-1]))  # ~30 K at the end, as the Plexiglas sample
    noise = np.random.default_rng(3).normal(0.0, 0.045, out.shape)
    times = np.arange(out.shape[0]) / RATE
    return Thermogram(295.0 + scale * out + noise, times, "K", COLD / RATE, None, COLD)


@pytest.mark.parametrize("low", [0.8, 0.27])
def test_a_lamp_spot_on_a_plate_beyond_reach_gives_no_wall_loss(low: float) -> None:
    # the sound reference semi-infinite (the lamp warms up), no pixel pitch (no lateral
    # check, as on the Plexiglas file): lateral flow under the spot must not read as resolved
    # walls, which would be wall-loss regions (thermal.defect_walls) [none; without the
    # reach test (thermal.analysis_reach) 8 and 6 false regions of 5-87 px]
    opts = AnalysisOptionsModel(excitation="step", diffusivity_m2s=ALPHA)
    result = analyse(_spot_step_plate(low), opts)
    assert result.material.semi_infinite_reference_m is not None
    assert not result.defects.regions, result.defects.regions
    assert (result.thickness.flags == 0).mean() <= 0.05


def test_a_probe_record_without_a_sound_area_keeps_the_plain_model() -> None:
    # one pixel (a 1-D probe): no sound area to take a curve from, so no semi-infinite
    # reference, and no error; the warm-up lamp's curve then misfits the plain model
    th = _record(lamp_s=1.5, drift_per_s=0.005)
    probe = Thermogram(th.frames[:, 8:9, 8:9], th.times_s, "K", th.pulse_start_s, None, COLD)
    result = analyse(probe, AnalysisOptionsModel(excitation="step", diffusivity_m2s=ALPHA))
    assert result.material.model == "slab"
    # unresolved as model_misfit, not a wrong "ok" wall [misfit 10.7 %]
    assert (result.thickness.flags[0, 0], result.thickness.reasons[0, 0]) == (3, 7)
