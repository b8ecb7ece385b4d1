"""Accuracy of analyse() on adiabatic slabs 0.8-4.5 mm at 50 mK, default settings + diffusivity.

Data we did not fit to: the classic cosine series of the adiabatic slab
(:func:`thermal.thickness.adiabatic_slab_forward`, independent of the Laplace-domain slab the
analysis uses), a 50 ms pulse, 40 cold frames, 60 s at 20 Hz, Gaussian noise of 50 mK
(seed 0). Stated accuracy (asserted; measured in brackets): model method < 1 % at every
thickness [<= 0.25 %]; blind method < 5 % [4.3, 1.6, 2.7, 1.3, 4.2 %]; no pixel flagged thin
or unresolved, and none defect but on the thinnest stripe (it differs from the other four).
"""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.analysis import AnalysisOptionsModel
from thermal.analysis import analyse
from thermal.thermogram import Thermogram
from thermal.thickness import DEFECT, OK, adiabatic_slab_forward

ALPHA = 4.5e-7
WALLS_M = (0.8e-3, 1.5e-3, 2.5e-3, 3.5e-3, 4.5e-3)


@pytest.fixture(scope="module")
def slabs() -> tuple[Thermogram, np.ndarray]:
    truth = np.concatenate([np.full((6, 6), z) for z in WALLS_M], axis=1)
    rate, n_cold, pulse = 20.0, 40, 0.05
    t = (np.arange(n_cold + 1200) - n_cold) / rate
    fwd = adiabatic_slab_forward(ALPHA, pulse, rise_k=2.0)
    frames = np.zeros((t.size, *truth.shape))
    for z in WALLS_M:
        frames[:, truth == z] = np.where(t > 0, fwd(z, np.clip(t, 0, None)), 0.0)[:, None]
    frames += 293.0 + np.random.default_rng(0).normal(0.0, 0.05, frames.shape)
    th = Thermogram.from_frame_rate(
        frames.astype(np.float32), rate, pulse_start_s=n_cold / rate, pulse_s=pulse
    )
    return th, truth


@pytest.mark.parametrize(("method", "tolerance"), [("model", 0.01), ("blind", 0.05)])
def test_every_wall_within_tolerance(
    slabs: tuple[Thermogram, np.ndarray], method: str, tolerance: float
) -> None:
    th, _ = slabs
    res = analyse(th, AnalysisOptionsModel(method=method, diffusivity_m2s=ALPHA))
    flags = res.thickness.flags
    # every wall but the thinnest is OK; the 0.8 mm stripe may be called a defect: against the
    # other four walls (the estimated sound area) it holds its heat, which is the defect
    # rule's signature (thermal.defects); its wall is still reported and checked below
    assert np.all(flags[:, 6:] == OK) and np.all(np.isin(flags[:, :6], (OK, DEFECT)))
    z = res.thickness.thickness_m
    errors = [float(np.median(z[:, 6 * j : 6 * j + 6])) / w - 1 for j, w in enumerate(WALLS_M)]
    assert max(abs(e) for e in errors) < tolerance, errors
    if method == "blind":
        assert res.c1 == pytest.approx(np.pi / 2) and res.window == "from_pulse_start"
