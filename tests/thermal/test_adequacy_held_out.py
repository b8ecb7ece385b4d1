"""Held-out adequacy checks through ``thermoplan analyse``, on records the project did not make.

- **Two-layer walls** (exact 1-D solution written here: thermal quadrupoles of a skin on a
  host, inverted by Gaver-Stehfest, N = 14; numpy only, nothing from ``thermal``): skin
  0.3-2.0 mm of a resin (k 0.2 W/(m K), rho c 1.8e6 J/(m^3 K)), total 2.8-5.0 mm, host
  k 0.6, rho c 1.333e6 (alpha 4.5e-7, the diffusivity the user gives), 50 ms pulse, 60 s at
  20 Hz, 50 mK (seed 0), every skin below its total (skins 0.3, 0.8, 1.4, 2.0 x totals 2.8,
  3.9, 5.0 mm). Stated: at most 5 % of the pixels "ok" and more than 10 % off the total wall
  [measured 3.4 % (seeds 1, 2: 3.5, 3.3 %), all on 2.0/2.8 (41 of its 100 px, "ok" at
  5.2 mm), every other wall unresolved; 21.5 % before the thickness-drift test, all on 1.4/2.8
  (70 %), 2.0/2.8 (90 %) and 2.0/3.9 (97 %)]. A skin of half the wall or more fits the 1-D
  model of another diffusivity to 0.5-1.6 % (pooled, noise-free), under the residual
  tolerance, and reads 4.8-6.9 mm; what gives it away is that the onset and the approach of
  its rear wall read different walls (thermal.adequacy_drift: 8 % median on 2.0/2.8, 22-44 %
  on 1.4/2.8 and 2.0/3.9, against -2.3 to 0.6 % for the one-layer walls below). Not claimed:
  a thicker skin still (2.0/2.8 is 71 % skin; its drift is not shown above 5 % on 41 %).
- **A 1-D slab at 50 mK** made by the same solver with skin = host: every pixel "ok" or a
  defect call, median within 1 % [measured in the test's message on failure].
- **A lamp-spot plate** (3-D explicit finite differences written here, numpy only: a uniform
  3 mm plate under an off-centre Gaussian flash, relative irradiance 0.27-1, 0.5 mm pixels,
  50 mK): at most 5 % "ok" and more than 10 % off [0 %], with lateral_flow among the
  reasons; the same plate heated uniformly stays "ok" [99.3 % at 3.046 mm].
- **example-data2 + 30 mK** (the shared pyThermoNDT file, noise added here, seeds 1-3):
  at most 5 % "ok" and more than 10 % off 3.8 mm [0 % for each seed; the per-pixel rule
  alone gave 99.3 % "ok" at 5.56 mm].
"""

from __future__ import annotations

import json
from dataclasses import replace
from math import factorial
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from service.cli import app
from thermal.io import read_thermogram, write_thermogram
from thermal.thermogram import Thermogram

ALPHA_HOST = 4.5e-7
HOST = (0.6, 1.333e6)  # k W/(m K), rho c J/(m^3 K)
SKIN = (0.2, 1.8e6)
RATE, N_COLD, PULSE_S, DURATION_S = 20.0, 40, 0.05, 60.0


def _stehfest(n: int) -> np.ndarray:
    v = np.zeros(n)
    half = n // 2
    for i in range(1, n + 1):
        total = 0.0
        for k in range((i + 1) // 2, min(i, half) + 1):
            total += (
                k**half
                * factorial(2 * k)
                / (
                    factorial(half - k)
                    * factorial(k)
                    * factorial(k - 1)
                    * factorial(i - k)
                    * factorial(2 * k - i)
                )
            )
        v[i - 1] = (-1) ** (i + half) * total
    return v


def _quad(p: np.ndarray, thickness: float, k: float, rho_c: float) -> np.ndarray:
    """Quadrupole (..., 2, 2) of a layer at Laplace variables p."""
    q = np.sqrt(p * rho_c / k)
    ch, sh = np.cosh(q * thickness), np.sinh(q * thickness)
    return np.stack([np.stack([ch, sh / (k * q)], -1), np.stack([k * q * sh, ch], -1)], -2)


def _cumulative(t: np.ndarray, skin_m: float, total_m: float) -> np.ndarray:
    """Integral over [0, t] of the front-face response to a unit Dirac flash (Stehfest of
    Z(p) / p, smooth in t, where Z = M11 / M21 is the wall's front-face impedance)."""
    v = _stehfest(14)
    ln2 = np.log(2.0)
    p = ln2 / t[:, None] * np.arange(1, 15)[None, :]
    layers = [_quad(p, skin_m, *SKIN)] if skin_m > 0 else []
    layers.append(_quad(p, total_m - skin_m, *HOST))
    m = layers[0]
    for layer in layers[1:]:
        m = m @ layer
    return np.asarray(ln2 / t * (m[..., 0, 0] / m[..., 1, 0] / p * v[None, :]).sum(axis=1))


def two_layer_rise(t: np.ndarray, skin_m: float, total_m: float, energy: float) -> np.ndarray:
    """Front-face rise (K) of a skin on a host, adiabatic rear, a square pulse of ``energy``
    J/m^2 over PULSE_S starting at t = 0 (t > 0): the flash response averaged over the pulse."""
    before = t - PULSE_S
    late = np.zeros_like(t)
    late[before > 0] = _cumulative(before[before > 0], skin_m, total_m)
    return energy / PULSE_S * (_cumulative(t, skin_m, total_m) - late)


def _record(walls: list[tuple[float, float]], sigma_k: float, seed: int, patch: int) -> Thermogram:
    t = (np.arange(N_COLD + int(DURATION_S * RATE)) - N_COLD) / RATE
    hot = t > 0
    frames = np.zeros((t.size, patch, patch * len(walls)))
    energy = 2.0 * HOST[1] * 3e-3  # ~2 K adiabatic rise of a 3 mm host wall
    for j, (skin, total) in enumerate(walls):
        curve = np.zeros(t.size)
        curve[hot] = two_layer_rise(t[hot], skin, total, energy)
        frames[:, :, j * patch : (j + 1) * patch] = curve[:, None, None]
    frames += 293.0 + np.random.default_rng(seed).normal(0.0, sigma_k, frames.shape)
    return Thermogram.from_frame_rate(
        frames.astype(np.float32), RATE, pulse_start_s=N_COLD / RATE, pulse_s=PULSE_S
    )


def _analyse(path: Path, out: Path, alpha: str) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    result = CliRunner().invoke(
        app, ["analyse", str(path), "--out", str(out), "--diffusivity-m2s", alpha]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    return summary, np.load(out / "flags.npy"), np.load(out / "thickness_m.npy")


def test_stehfest_solver_is_the_adiabatic_slab() -> None:
    # the oracle's own check: a single layer against the cosine series of the adiabatic slab
    t = np.concatenate([np.linspace(0.06, 0.5, 10), np.linspace(0.6, 60.0, 50)])
    z, energy = 3e-3, 4e3
    got = two_layer_rise(t, 0.0, z, energy)
    tp, alpha = PULSE_S, HOST[0] / HOST[1]
    nn = np.arange(1, 400)[:, None]
    decay = np.pi**2 * nn**2 * alpha / z**2
    # the pulse: mean over [t - tp, t] of the Dirac response (t > tp here)
    terms = (np.exp(-decay * (t - tp)) - np.exp(-decay * t)) / (decay * tp)
    series = energy / (HOST[1] * z) * (1.0 + 2.0 * terms.sum(axis=0))
    assert np.allclose(got, series, rtol=2e-3)


@pytest.mark.slow
def test_two_layer_walls_are_not_ok_and_wrong(tmp_path: Path) -> None:
    skins, totals = (0.3e-3, 0.8e-3, 1.4e-3, 2.0e-3), (2.8e-3, 3.9e-3, 5.0e-3)
    walls = [(s, t) for s in skins for t in totals if s < t]  # the only physical constraint
    patch = 10
    path = tmp_path / "two_layer.npz"
    write_thermogram(_record(walls, 0.05, 0, patch), path)
    summary, flags, z = _analyse(path, tmp_path / "out", str(ALPHA_HOST))
    truth = np.concatenate([np.full((patch, patch), tot) for _, tot in walls], axis=1)
    wrong = (flags == 0) & (np.abs(z / truth - 1) > 0.10)
    assert wrong.mean() <= 0.05, (wrong.mean(), summary["thickness"])
    # the thick skins, which fit the residual tests, are refused by the drift test
    assert summary["thickness"]["reasons"].get("thickness_drift", 0) > 1.5 * patch * patch


@pytest.mark.slow
def test_one_layer_walls_stay_ok_within_one_percent(tmp_path: Path) -> None:
    walls = [(0.0, t) for t in (1.5e-3, 2.8e-3, 3.9e-3)]
    patch = 12
    path = tmp_path / "slab.npz"
    write_thermogram(_record(walls, 0.05, 0, patch), path)
    _, flags, z = _analyse(path, tmp_path / "out", str(ALPHA_HOST))
    for j, (_, total) in enumerate(walls):
        sl = np.s_[:, j * patch : (j + 1) * patch]
        assert np.isin(flags[sl], (0, 2)).mean() > 0.9, np.bincount(flags[sl].ravel())
        assert np.nanmedian(z[sl]) == pytest.approx(total, rel=0.01)


@pytest.mark.shared_data
@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_example_data2_with_30_mk_is_not_ok_and_wrong(
    shared_data: Path, tmp_path: Path, seed: int
) -> None:
    src = shared_data / "thermography" / "example-data2.hdf5"
    if not src.is_file():
        pytest.skip(f"{src} is absent")
    th = read_thermogram(src)
    noise = np.random.default_rng(seed).normal(0.0, 0.03, th.frames.shape)
    path = tmp_path / "noisy.h5"
    write_thermogram(replace(th, frames=(th.frames + noise).astype(np.float32)), path)
    summary, flags, z = _analyse(path, tmp_path / "out", "4.4689e-7")
    wrong = (flags == 0) & (np.abs(z / 3.8e-3 - 1) > 0.10)
    assert wrong.mean() <= 0.05, summary["thickness"]
    assert summary["thickness"]["reasons"].get("model_misfit", 0) > 0.9 * flags.size


def lamp_spot_plate(
    sigma_k: float, seed: int, *, size: int = 32, pitch_m: float = 0.5e-3, spot: bool = True
) -> tuple[Thermogram, np.ndarray]:
    """A uniform 3 mm plate (alpha 4.5e-7, isotropic) under a flash whose irradiance is an
    off-centre Gaussian spot (relative 0.27-1 over the view), by explicit 3-D finite
    differences written here (numpy only; adiabatic faces, 24 cells through the wall, the
    front face the first cell's centre, 40 cold frames, 60 s at 20 Hz). Also the
    irradiance (h, w)."""
    alpha, wall, nz = ALPHA_HOST, 3e-3, 24
    dz = wall / nz
    dt = 0.9 / (2.0 * alpha * (2.0 / pitch_m**2 + 1.0 / dz**2))
    yy, xx = np.mgrid[0:size, 0:size] * pitch_m
    cx, cy = 0.3 * size * pitch_m, 0.35 * size * pitch_m
    far = np.max((xx - cx) ** 2 + (yy - cy) ** 2)
    s2 = far / (2.0 * np.log(1.0 / 0.27))  # the farthest pixel gets 0.27
    irr = np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2.0 * s2)) if spot else np.ones_like(xx)
    temp = np.zeros((nz, size, size))
    temp[0] = 2.0 * wall / dz * irr  # a flash of 2 K adiabatic rise at the spot's peak
    steps_per_frame = int(np.ceil(1.0 / RATE / dt))
    dt = 1.0 / RATE / steps_per_frame
    n = int(DURATION_S * RATE)
    out = np.zeros((N_COLD + n, size, size))
    for i in range(n):
        out[N_COLD + i] = temp[0]
        for _ in range(steps_per_frame):
            p = np.pad(temp, 1, mode="edge")  # adiabatic on every face
            lap = (p[2:, 1:-1, 1:-1] - 2 * temp + p[:-2, 1:-1, 1:-1]) / dz**2
            lap += (p[1:-1, 2:, 1:-1] - 2 * temp + p[1:-1, :-2, 1:-1]) / pitch_m**2
            lap += (p[1:-1, 1:-1, 2:] - 2 * temp + p[1:-1, 1:-1, :-2]) / pitch_m**2
            temp = temp + alpha * dt * lap
    out += 293.0 + np.random.default_rng(seed).normal(0.0, sigma_k, out.shape)
    th = Thermogram.from_frame_rate(
        out.astype(np.float32),
        RATE,
        pulse_start_s=(N_COLD - 1) / RATE,
        pulse_s=1.0 / RATE,
        metadata={"pixel_pitch_m": pitch_m},
    )
    return th, irr


def test_lateral_share_of_a_gaussian_field() -> None:
    # T(x, y, t) = t-independent Gaussian of width s: the share is alpha * T * laplacian / T
    # integrated over the window, laplacian(G) / G = (r^2 / s^4 - 2 / s^2) analytically
    from thermal.lateral import lateral_share

    pitch, s, alpha = 0.5e-3, 6e-3, 4.5e-7
    yy, xx = (np.mgrid[0:48, 0:48] - 23.5) * pitch
    g = np.exp(-(xx**2 + yy**2) / (2 * s**2))
    t = np.linspace(0.0, 40.0, 81)
    frames = np.broadcast_to(g, (t.size, *g.shape))
    share = lateral_share(frames, t, pitch, alpha, smoothing_px=0.5)
    r2 = xx**2 + yy**2
    # smoothing by 0.5 px widens s^2 by (0.25 mm)^2: exact for the Gaussian
    s2 = s**2 + (0.5 * pitch) ** 2
    smooth_g = s**2 / s2 * np.exp(-r2 / (2 * s2))
    expected = alpha * 40.0 * smooth_g * (r2 / s2**2 - 2 / s2) / smooth_g
    inner = np.s_[12:36, 12:36]
    assert np.allclose(share[inner], expected[inner], rtol=0.05, atol=0.002)


@pytest.mark.slow
def test_lamp_spot_plate_is_not_ok_and_wrong(tmp_path: Path) -> None:
    # 3 mm plate, off-centre spot 0.27-1, 50 mK: the per-pixel rule gave 100 % "ok" at
    # 1.33-3.79 mm. Now at most 5 % "ok" and > 10 % off [0 %], lateral_flow among the
    # reasons [225 of 1024 px; the pooled adequacy test takes 692 more, the thickness drift 93]
    th, _ = lamp_spot_plate(0.05, 0)
    path = tmp_path / "spot.npz"
    write_thermogram(th, path)
    summary, flags, z = _analyse(path, tmp_path / "out", str(ALPHA_HOST))
    wrong = (flags == 0) & (np.abs(z / 3e-3 - 1) > 0.10)
    assert wrong.mean() <= 0.05, summary["thickness"]
    assert summary["thickness"]["reasons"].get("lateral_flow", 0) > 0.05 * flags.size
    assert summary["pixel_pitch_m"] == pytest.approx(0.5e-3)


@pytest.mark.slow
def test_uniformly_heated_fd_plate_is_ok(tmp_path: Path) -> None:
    # the same solver, uniform flash: the oracle's own check and the lateral check's false
    # alarms [99.3 % "ok" at 3.046 mm: the FD front cell's +1.5 %]
    th, _ = lamp_spot_plate(0.05, 0, spot=False)
    path = tmp_path / "uniform.npz"
    write_thermogram(th, path)
    _, flags, z = _analyse(path, tmp_path / "out", str(ALPHA_HOST))
    assert (flags == 0).mean() > 0.95
    assert np.nanmedian(z[flags == 0]) == pytest.approx(3e-3, rel=0.03)
