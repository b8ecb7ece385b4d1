"""thermal.delamination on synthetic records made with the exact 1-D quadrupole: every pixel the
response of its wall times its own absorbed flux and emissivity (a footprint across the view),
two walls side by side, plus seeded white noise of a known sigma. The rule's z is unit normal
on sound pixels, noise alone makes no region over ten seeds, and a disc of the delaminated
stack is found where it is, at its depth (the estimator's consistency: the same 1-D model
makes and reads the gap; the 3-D check is the quick demo's, tests/service/test_report_demo.py).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from thermal.boundary import Boundary
from thermal.delamination import (
    DelaminationOptions,
    _smoothed,
    _z_image,
    bonferroni_z,
    detect_delaminations,
    slope_images,
)
from thermal.errors import ThermalError
from thermal.fe3d import AIR_GAP, delaminated_laminate
from thermal.laminate import paper_cfrp
from thermal.quadrupole import step_response

RATE, COLD, PULSE, LAG = 10.0, 10, 2.0, 0.3
H, W = 40, 48
WALLS = {0: 2.05e-3, 1: 2.64e-3}  # the left and right halves of the view
SIGMA = 0.00625  # the quick twin's noise per binned pixel, K
GAP = replace(AIR_GAP, thickness_m=50e-6)


def _rise(wall_m: float, depth_m: float | None, t: np.ndarray) -> np.ndarray | None:
    lam = paper_cfrp(wall_m)
    if depth_m is not None:
        try:
            lam = delaminated_laminate(lam, depth_m, GAP)
        except ThermalError:  # no gap fits there
            return None
    both = np.concatenate([t, t - PULSE])
    g = np.where(both > 0, step_response(lam, Boundary(), np.maximum(both, 1e-9), LAG), 0.0)
    return np.asarray(g[: t.size] - g[t.size :])


def _model(g: int, depth_m: float | None, t: np.ndarray) -> np.ndarray | None:
    return _rise(WALLS[g], depth_m, t)


def _record(seed: int, disc: tuple[int, int, float] | None = None, depth_m: float = 0.8e-3):
    """frames (n, H, W) K, times since the heating start (n,), groups (H, W)."""
    t = (np.arange(COLD + 70) - COLD) / RATE + 0.05
    groups = np.zeros((H, W), dtype=np.int64)
    groups[:, W // 2 :] = 1
    v, u = np.mgrid[0:H, 0:W]
    # a lamp footprint and an emissivity falling off to one side: 600 -> ~150 W/m^2 apparent
    flux = 600.0 * np.exp(-(((u - 20) / 30.0) ** 2 + ((v - 18) / 25.0) ** 2)) * (1 - 0.3 * u / W)
    curves = {g: _rise(w, None, t) for g, w in WALLS.items()}
    frames = np.empty((t.size, H, W))
    for g, c in curves.items():
        m = groups == g
        frames[:, m] = c[:, None] * flux[m][None, :]
    if disc is not None:
        cx, cy, r = disc
        inside = (u - cx) ** 2 + (v - cy) ** 2 <= r * r
        gap = _rise(WALLS[int(groups[cy, cx])], depth_m, t)
        assert gap is not None
        frames[:, inside] = gap[:, None] * flux[inside][None, :]
    frames += 292.88 + np.random.default_rng(seed).normal(0.0, SIGMA, frames.shape)
    return frames, t, groups


def test_the_z_of_sound_pixels_is_unit_normal() -> None:
    frames, t, groups = _record(seed=1)
    rise = frames - frames[:COLD].mean(axis=0)
    after = t > 0
    opts = DelaminationOptions()
    slopes, sigmas, _ = slope_images(rise[after], t[after], SIGMA, opts)
    judged = np.ones((H, W), dtype=bool)
    z = np.array(
        [_z_image(s, sg, groups, judged, opts)[0] for s, sg in zip(slopes, sigmas, strict=True)]
    )
    # the propagated sigma is the slope's scatter: unit spread, no bias, per image
    assert np.std(z, axis=(1, 2)) == pytest.approx(np.ones(len(z)), abs=0.12)
    assert np.abs(np.mean(z, axis=(1, 2))).max() < 0.1
    # the smoothed z keeps unit variance under white noise (its own renormalisation)
    rng = np.random.default_rng(2)
    white = _smoothed(rng.standard_normal((200, 200)), np.ones((200, 200), bool), 1.0)
    assert np.std(white[10:-10, 10:-10]) == pytest.approx(1.0, abs=0.03)


def test_noise_alone_makes_no_region_over_ten_seeds() -> None:
    found = 0
    for seed in range(10):
        frames, t, groups = _record(seed)
        m = detect_delaminations(frames, t, COLD, groups)
        found += len(m.regions)
        assert m.sigma_k == pytest.approx(SIGMA, rel=0.05)  # the cold frames' pooled noise
    # the Bonferroni threshold allows 0.01 per record: 10 records expect 0.1 at most
    assert found == 0
    assert bonferroni_z(0.01, 1.0) == pytest.approx(2.326, abs=1e-3)


@pytest.mark.parametrize("depth_mm", [0.5, 0.8, 1.2])
def test_a_delaminated_disc_is_found_where_it_is_at_its_depth(depth_mm: float) -> None:
    frames, t, groups = _record(seed=3, disc=(14, 20, 3.0), depth_m=depth_mm * 1e-3)
    m = detect_delaminations(frames, t, COLD, groups, depth_model=_model)
    assert len(m.regions) == 1, m.regions
    (r,) = m.regions
    assert np.hypot(r.centroid_px[0] - 14, r.centroid_px[1] - 20) < 1.0
    assert r.peak_z > m.threshold
    # the same 1-D stack makes and reads it: depth within 5 %, the contrast at full scale
    assert r.depth_m == pytest.approx(depth_mm * 1e-3, rel=0.05)
    assert r.contrast_scale == pytest.approx(1.0, rel=0.2)


def test_a_record_without_signal_is_not_judged() -> None:
    frames, t, groups = _record(seed=4)
    flat = np.full_like(frames, 292.88) + np.random.default_rng(5).normal(0, SIGMA, frames.shape)
    m = detect_delaminations(flat, t, COLD, groups)
    assert not m.judged.any() and m.regions == () and m.threshold == np.inf
