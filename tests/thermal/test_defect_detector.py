"""The defect detector's parts against oracles, and the detector on records with known answers.

- LTS sound level: a quadratic background holding a patch over 30 % of a 64 px view is
  recovered (the plain least-squares quadratic is pulled by it: shown, so the test can fail).
- Peak threshold: on Gaussian-smoothed white noise (exact field, any seed) the share of
  fields whose maximum passes it is near the false-alarm rate asked for.
- Octave slopes: an exact power law t^0.37 gives 0.37; on white noise the least-squares
  slope's scatter is below the two-frame slope's by about sqrt(frames / 6).
- Two buried walls at two depths (exact 1-D series of the adiabatic slab, written here) are
  both found, at their own times, and the rest stays sound.
- A sound plate under a lamp spot (3-D explicit finite differences written here, as in
  test_adequacy_held_out; relative irradiance 0.8-1, mild, and 0.27-1): no defect region.
- Wall losses (thermal.defect_walls): an accepted patch apart from the found regions is added,
  one on a region's flank or below the minimum size is not; one touching a region of its own
  depth (within 2 sigma) joins it.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from thermal.defect_slope import log_slope_images
from thermal.defect_sound import sound_level
from thermal.defect_threshold import peak_threshold
from thermal.defects import detect_defects_in_time


def _quadratic(n: int) -> np.ndarray:
    y, x = (np.mgrid[:n, :n] / (n - 1)) - 0.5
    return 1.0 + 0.4 * x - 0.3 * y + 0.8 * x * x + 0.5 * y * y - 0.6 * x * y


def test_sound_level_is_not_pulled_by_a_defect_of_30_percent() -> None:
    n = 64
    back = _quadratic(n)
    patch = np.zeros((n, n), dtype=bool)
    patch[10:45, 20:55] = True  # 1225 px = 30 % of the view
    rng = np.random.default_rng(0)
    image = back + 0.5 * patch + rng.normal(0.0, 0.01, back.shape)
    level = sound_level(image)
    assert np.abs(level.surface - back).max() < 0.01
    assert level.sigma == pytest.approx(0.01, rel=0.15)
    assert not level.sound[patch].any() and level.sound[~patch].mean() > 0.95
    # the plain fit, for contrast: off by more than 30 sigma somewhere
    y, x = (np.mgrid[:n, :n] / (n - 1)) - 0.5
    a = np.stack([np.ones(n * n), *(v.ravel() for v in (x, y, x * x, y * y, x * y))], axis=1)
    plain = (a @ np.linalg.lstsq(a, image.ravel(), rcond=None)[0]).reshape(n, n)
    assert np.abs(plain - back).max() > 0.3


def test_peak_threshold_keeps_its_false_alarm_rate() -> None:
    rng = np.random.default_rng(1)
    rate, fields, hits = 0.2, 120, 0
    for _ in range(fields):
        # wrap mode and a crop: a stationary field, as the theory assumes
        z = ndimage.gaussian_filter(rng.normal(size=(76, 76)), 2.0, mode="wrap")[6:-6, 6:-6]
        z /= z.std()
        hits += z.max() > peak_threshold(z, np.ones(z.shape, dtype=bool), 1.0, rate)
    # binomial(120, 0.2): 24 +- 4.4; the EC formula is an upper bound at moderate z
    assert 8 <= hits <= 34, hits


def test_octave_slope_of_a_power_law_and_its_noise() -> None:
    t = np.arange(1, 2001) * 0.01
    frames = np.broadcast_to((2.0 * t**0.37)[:, None, None], (t.size, 4, 5))
    slopes, starts = log_slope_images(frames, t, count=10)
    assert np.allclose(slopes, 0.37, atol=1e-9) and starts[0] == pytest.approx(0.01)
    rng = np.random.default_rng(2)
    noisy = 10.0 + rng.normal(0.0, 0.05, (t.size, 20, 20))
    fitted, starts = log_slope_images(noisy, t, count=10)
    k = int(np.searchsorted(starts, 5.0))  # a window of ~500 frames
    i0 = int(np.searchsorted(t, starts[k]))
    i1 = int(np.searchsorted(t, 2 * starts[k]))
    two = (np.log(noisy[i1]) - np.log(noisy[i0])) / np.log(t[i1] / t[i0])
    # ln T noise 0.005; the LS slope over m frames evenly spread in ln t over ln 2 has
    # sigma 0.005 / (sqrt(m) sd(ln t)) with sd(ln t) ~ ln2 / sqrt(12): ratio ~ sqrt(m / 6)
    ratio = two.std() / fitted[k].std()
    assert ratio > 0.5 * np.sqrt((i1 - i0) / 6.0), ratio


def _slab(t: np.ndarray, wall_m: float, alpha: float) -> np.ndarray:
    """Front face of an adiabatic slab after a unit flash (exact series, 1 K plateau)."""
    n = np.arange(1, 200)[:, None]
    return 1.0 + 2.0 * np.exp(-((n * np.pi / wall_m) ** 2) * alpha * t[None, :]).sum(axis=0)


def test_two_walls_at_two_depths_are_both_found() -> None:
    alpha, rate = 4.5e-7, 20.0
    t = np.arange(1, int(30 * rate) + 1) / rate
    h, w = 48, 72
    walls = np.full((h, w), 4e-3)
    shallow, deep = np.zeros((h, w), bool), np.zeros((h, w), bool)
    shallow[14:30, 10:26] = True
    deep[16:32, 44:62] = True
    walls[shallow], walls[deep] = 1.0e-3, 2.5e-3
    curves = {d: _slab(t, d, alpha) for d in np.unique(walls)}
    frames = np.empty((t.size, h, w), dtype=np.float32)
    for d, c in curves.items():
        frames[:, walls == d] = c[:, None]
    frames += np.random.default_rng(3).normal(0.0, 0.03, frames.shape).astype(np.float32)
    found = detect_defects_in_time(frames, t)
    assert len(found.regions) == 2, found.regions
    for patch in (shallow, deep):
        hit = found.defects & patch
        assert hit.sum() / (found.defects[ndimage.binary_dilation(patch, iterations=4)]).sum() > 0.9
        assert (
            hit.sum() / (found.defects | patch)[ndimage.binary_dilation(patch, iterations=4)].sum()
            > 0.6
        )
    assert not found.defects[~ndimage.binary_dilation(shallow | deep, iterations=4)].any()


def _spot_plate(low: float, size: int = 48, pitch_m: float = 0.5e-3) -> np.ndarray:
    """Frames (n, size, size) K of a sound 3 mm plate (alpha 4.5e-7, isotropic) after a flash
    whose irradiance is an off-centre Gaussian spot falling to ``low`` at the farthest pixel:
    explicit 3-D finite differences (adiabatic faces, 16 cells through the wall, the front
    face the first cell's centre), 40 cold frames then 30 s at 20 Hz, 50 mK, seed 0."""
    alpha, wall, nz, rate = 4.5e-7, 3e-3, 16, 20.0
    dz = wall / nz
    dt = 0.9 / (2.0 * alpha * (2.0 / pitch_m**2 + 1.0 / dz**2))
    yy, xx = np.mgrid[0:size, 0:size] * pitch_m
    cx, cy = 0.3 * size * pitch_m, 0.35 * size * pitch_m
    r2 = (xx - cx) ** 2 + (yy - cy) ** 2
    irr = np.exp(-r2 / (2.0 * r2.max() / (2.0 * np.log(1.0 / low))))
    temp = np.zeros((nz, size, size))
    temp[0] = 2.0 * wall / dz * irr  # 2 K adiabatic rise at the spot's peak
    steps = int(np.ceil(1.0 / rate / dt))
    dt = 1.0 / rate / steps
    out = np.zeros((40 + int(30 * rate), size, size))
    for i in range(out.shape[0] - 40):
        out[40 + i] = temp[0]
        for _ in range(steps):
            p = np.pad(temp, 1, mode="edge")
            lap = (p[2:, 1:-1, 1:-1] + p[:-2, 1:-1, 1:-1] - 2 * temp) / dz**2
            lap += (p[1:-1, 2:, 1:-1] + p[1:-1, :-2, 1:-1] - 2 * temp) / pitch_m**2
            lap += (p[1:-1, 1:-1, 2:] + p[1:-1, 1:-1, :-2] - 2 * temp) / pitch_m**2
            temp = temp + alpha * dt * lap
    return out + 293.0 + np.random.default_rng(0).normal(0.0, 0.05, out.shape)


@pytest.mark.slow
@pytest.mark.parametrize("low", [0.27, 0.8])
def test_lamp_spot_on_a_sound_plate_gives_no_defect(low: float) -> None:
    # the detector's inputs as thermal.analysis gives them: the rise over the cold frames
    # from the first frame after the 50 ms pulse, slopes from 3 pulse lengths. With the mild
    # spot (0.8-1) no image's peak reaches the threshold [max z 4.0 at 4.4]; with the strong
    # one (0.27-1) a 600 px region peaks at 12 sigma in the corner the spot's heat flows to
    # (t 6-8 s), dropped only because its peak lies in the border strip.
    frames = _spot_plate(low)
    rise = frames[40:] - frames[:39].mean(axis=0)
    t = np.arange(1, rise.shape[0] + 1) / 20.0
    found = detect_defects_in_time(rise, t, earliest_s=3 * 0.05)
    assert not found.regions and not found.defects.any()


def test_wall_losses_are_added_apart_from_found_regions() -> None:
    # thermal.defect_walls: an "ok" patch away from the found region becomes a region; one on
    # the found region's flank (within its halo) and one below min_pixels do not
    from thermal.defect_walls import with_wall_losses
    from thermal.defects import DefectMap, DefectRegion

    labels = np.zeros((30, 60), dtype=np.int32)
    labels[5:15, 5:15] = 1
    found = DefectMap(
        labels > 0, np.zeros(labels.shape), (DefectRegion(100, (9.5, 9.5), None),), labels
    )
    ok = np.zeros(labels.shape, dtype=bool)
    ok[5:15, 17:20] = True  # 2 px from the found region: its flank
    ok[10:20, 35:45] = True  # a separate wall loss
    ok[25:27, 55:57] = True  # 4 px: below min_pixels
    more = with_wall_losses(found, ok, min_pixels=5, halo_px=6)
    assert len(more.regions) == 2 and more.regions[1].pixels == 100
    assert more.regions[1].centroid_px == pytest.approx((39.5, 14.5))
    np.testing.assert_array_equal(
        more.labels == 2, np.pad(np.ones((10, 10)), ((10, 10), (35, 15))) > 0
    )
    assert with_wall_losses(found, np.zeros(labels.shape, dtype=bool), 5, 6) is found


def test_a_wall_loss_touching_a_region_of_its_own_depth_joins_it() -> None:
    # the rest of a defect its contrast image sized smaller joins it (walls within 2 sigma of
    # its depth); a flank reading another wall does not
    from thermal.defect_walls import with_wall_losses
    from thermal.defects import DefectMap, DefectRegion

    labels = np.zeros((30, 40), dtype=np.int32)
    labels[10:16, 10:16] = 1
    region = DefectRegion(36, (12.5, 12.5), 3e-3, 1e-4)
    found = DefectMap(labels > 0, np.zeros(labels.shape), (region,), labels)
    ok = np.zeros(labels.shape, dtype=bool)
    ok[8:18, 8:18] = True  # around the found region
    for wall, joined in ((3.15e-3, True), (3.3e-3, False)):
        more = with_wall_losses(found, ok, 5, 6, np.full(labels.shape, wall))
        if joined:
            assert len(more.regions) == 1 and more.regions[0].pixels == 100
            assert more.regions[0].centroid_px == pytest.approx((12.5, 12.5))
        else:
            assert more is found
