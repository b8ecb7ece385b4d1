"""The reference thermography files (../shared/data/thermography) against their ground truth.

Stated results (asserted):
- pyThermoNDT HDF5 files: the PPT phase image at the first bin separates DefectMask from the
  rest with ROC-AUC >= 0.95 (Simulation_Data1) and >= 0.75 (example-data2);
- defect depth from the blind frequency of the defect-vs-sound phase contrast (C1 = 1.82):
  within 10 % of dp_def for Simulation_Data1 (0.868 mm), within 40 % for example-data2
  (1.334 mm; its edges cool laterally, which the 1-D theory ignores), and ranked correctly;
- model-based thickness (adiabatic slab, alpha3 from the file) of Simulation_Data1's plate:
  median within 2 % of th_mat = 1.3 mm;
- Plexiglas MAT sample: the three flat-bottom holes rank 1 < 2 < 3 mm by thermal contrast and
  by the PPT phase contrast at the first bin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.stats import rankdata

from thermal.io import read_thermogram
from thermal.ppt import PPTOptions, ppt, ppt_sequence
from thermal.preprocess import cooling_sequence
from thermal.thickness import (
    adiabatic_slab_forward,
    blind_frequency,
    build_phase_table,
    model_thickness,
    reference_phase,
)

pytestmark = pytest.mark.shared_data

SOUND_BOX = (0, 0, 20, 20)  # top-left corner: no defect in either file


def _file(shared_data: Path, name: str) -> Path:
    path = shared_data / "thermography" / name
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    return path


def _auc(score: np.ndarray, positive: np.ndarray) -> float:
    """ROC-AUC by the Mann-Whitney rank sum (independent of any threshold)."""
    r = rankdata(score.ravel())
    m = positive.ravel()
    n1, n0 = m.sum(), (~m).sum()
    return float((r[m].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


@pytest.fixture(scope="module", params=["Simulation_Data1.hdf5", "example-data2.hdf5"])
def sim(request, shared_data: Path):
    th = read_thermogram(_file(shared_data, request.param))
    seq = cooling_sequence(th)
    return request.param, th, seq, ppt_sequence(seq, PPTOptions(max_freq_hz=5.0))


def test_pythermondt_reader_ground_truth(sim) -> None:
    name, th, seq, _ = sim
    assert th.frames.shape == (1000, 100, 100) and th.unit == "K"
    assert float(th.frames[0].min()) == pytest.approx(293.15)
    mask = th.metadata["defect_mask"] > 0
    assert int(mask.sum()) == {"Simulation_Data1.hdf5": 1218, "example-data2.hdf5": 853}[name]
    rate = {"Simulation_Data1.hdf5": 262.515, "example-data2.hdf5": 30.867}[name]
    assert th.frame_rate_hz == pytest.approx(rate, rel=1e-4)
    assert th.metadata["simulation"]["alpha3_mat"] == pytest.approx(4.4689e-7, rel=1e-4)
    assert seq.pulse.source == "metadata" and seq.cold_frames_used == 1


def test_phase_image_detects_the_defect(sim) -> None:
    name, th, _, res = sim
    mask = th.metadata["defect_mask"] > 0
    auc = 1.0 - _auc(res.phase[1], mask)  # the defect's phase is lower (later response)
    assert auc >= {"Simulation_Data1.hdf5": 0.95, "example-data2.hdf5": 0.75}[name], auc


def test_defect_depth_from_blind_frequency(sim) -> None:
    name, th, _, res = sim
    mask = th.metadata["defect_mask"] > 0
    alpha = th.metadata["simulation"]["alpha3_mat"]
    truth = th.metadata["simulation"]["dp_def"]
    contrast = np.median(res.phase[:, mask], axis=1) - reference_phase(res, SOUND_BOX)
    fb, _ = blind_frequency(contrast[:, None], res.freqs_hz)
    depth = 1.82 * np.sqrt(alpha / (np.pi * fb[0]))
    tol = {"Simulation_Data1.hdf5": 0.10, "example-data2.hdf5": 0.40}[name]
    assert abs(depth / truth - 1.0) < tol, (name, depth, truth)


def test_periodic_ppt_phase_is_the_plain_fft(sim) -> None:
    # the peer's phase (pyThermoNDT: numpy FFT of the record, bin by bin) to < 1e-5 rad
    _, _, seq, _ = sim
    frames = np.asarray(seq.frames[:, ::7, ::7], dtype=np.float64)
    ours = ppt(frames, seq.dt_s, PPTOptions(extension="periodic", max_freq_hz=5.0))
    plain = np.angle(np.fft.rfft(frames, axis=0))[: ours.freqs_hz.size]
    diff = np.angle(np.exp(1j * (ours.phase[1:] - plain[1:])))
    assert np.abs(diff).max() < 1e-5


def test_model_thickness_of_the_simulated_plate(shared_data: Path) -> None:
    th = read_thermogram(_file(shared_data, "Simulation_Data1.hdf5"))
    sim = th.metadata["simulation"]
    seq = cooling_sequence(th)
    res = ppt_sequence(seq, PPTOptions(max_freq_hz=30.0))
    fwd = adiabatic_slab_forward(sim["alpha3_mat"], th.pulse_s)
    table = build_phase_table(fwd, np.linspace(0.3e-3, 4e-3, 90), seq.times_s, seq.dt_s)
    tm = model_thickness(res, table)
    sound = th.metadata["defect_mask"] == 0
    assert np.median(tm.thickness_m[sound]) == pytest.approx(sim["th_mat"], rel=0.02)


def test_plexiglas_holes_rank_by_depth(shared_data: Path) -> None:
    th = read_thermogram(_file(shared_data, "sample32x32.mat"))
    assert th.frames.shape == (250, 32, 96) and th.frame_rate_hz == pytest.approx(5.0)
    seq = cooling_sequence(th)
    assert seq.pulse.step  # step heating: the window is the heating
    res = ppt_sequence(seq, PPTOptions(extension="hold"))

    def contrast(img: np.ndarray, tile: int) -> float:
        x0 = 32 * tile
        centre = img[12:20, x0 + 12 : x0 + 20].mean()
        border = np.concatenate([img[:3, x0 + 3 : x0 + 29], img[-3:, x0 + 3 : x0 + 29]]).mean()
        return float(centre - border)

    thermal = [contrast(seq.frames[-1], t) for t in range(3)]  # left to right: 1, 2, 3 mm
    phase = [contrast(res.phase[1], t) for t in range(3)]
    assert thermal[0] > thermal[1] > thermal[2] > 0  # shallower hole: hotter
    assert phase[0] < phase[1] < phase[2]  # shallower hole: earlier, more negative phase
