"""Processing on data it did not make: the four shared thermography files and the peer's method.

1. ``thermoplan analyse`` (through the CLI, with the options a user gives) on
   Simulation_Data1, example-data2 (pyThermoNDT), the Plexiglas step-heating sample and the
   synthetic adiabatic slabs: thickness against the ground truth, defect IoU, sound pixels
   flagged, time. The reference time is the plain FFT of the same record (numpy, the peer's).
2. Peer comparison on both simulated files: the peer's method is the plain FFT phase at bin 1
   (as pyThermoNDT computes it) with an Otsu threshold; ours is ``defects.npy``. ROC-AUC of
   the score images and IoU of the masks against ``GroundTruth/DefectMask``; the phase of our
   PPT with the periodic extension against the plain FFT (max difference), and with 'hold'.
3. The periodic vs hold extension: phase shift at bin 1, defect contrast (median phase of the
   defect minus the sound area), and the model method's thickness with each.

Needs ../shared/data (THERMOPLAN_SHARED_DATA); files that are absent are reported as such.
"""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
from scipy.stats import rankdata
from typer.testing import CliRunner

from api_schemas.analysis import AnalysisOptionsModel
from service.cli import app
from thermal.analysis import analyse
from thermal.io import read_thermogram
from thermal.ppt import PPTOptions, ppt
from thermal.preprocess import PreprocessOptions, cooling_sequence
from thermal.thermogram import Thermogram
from thermal.thickness import adiabatic_slab_forward

DATA = Path(os.environ.get("THERMOPLAN_SHARED_DATA", Path(__file__).parents[1] / "../shared/data"))
THERMO = DATA / "thermography"
ALPHA_HOST = "4.4689e-7"
REPEATS = 3

CASES: list[tuple[str, str, list[str], str]] = [
    ("Simulation_Data1.hdf5", "1.3 mm plate", ["--diffusivity-m2s", ALPHA_HOST], "sim"),
    (
        "Simulation_Data1.hdf5",
        "1.3 mm plate",
        ["--diffusivity-m2s", ALPHA_HOST, "--method", "blind"],
        "sim",
    ),
    ("example-data2.hdf5", "3.8 mm plate", ["--diffusivity-m2s", ALPHA_HOST], "sim"),
    (
        "example-data2.hdf5",
        "3.8 mm plate",
        ["--diffusivity-m2s", ALPHA_HOST, "--fit-material"],
        "sim",
    ),
    # issue 21's options: no nominal, no reference (thermal.analysis_reference)
    (
        "sample32x32.mat",
        "holes 1/2/3 mm",
        ["--excitation", "step", "--diffusivity-m2s", "1.1e-7"],
        "pmma",
    ),
    (
        "sample32x32.mat",
        "holes 1/2/3 mm",
        ["--excitation", "step", "--diffusivity-m2s", "1.1e-7", "--nominal-thickness-m", "5e-3"],
        "pmma",
    ),
    (
        "sample32x32.mat",
        "holes 1/2/3 mm",
        [
            "--excitation",
            "step",
            "--diffusivity-m2s",
            "1.1e-7",
            "--reference",
            "0,29,96,32",
            "--nominal-thickness-m",
            "5e-3",
        ],
        "pmma",
    ),
    (
        "sample32x32.mat",
        "holes 1/2/3 mm",
        [
            "--excitation",
            "step",
            "--diffusivity-m2s",
            "1.1e-7",
            "--reference",
            "0,0,96,3",
            "--nominal-thickness-m",
            "5e-3",
        ],
        "pmma",
    ),
]


def _auc(score: np.ndarray, positive: np.ndarray) -> float:
    r = rankdata(score.ravel())
    m = positive.ravel()
    n1, n0 = m.sum(), (~m).sum()
    return float((r[m].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def _otsu(x: np.ndarray, bins: int = 256) -> float:
    h, edges = np.histogram(x.ravel(), bins)
    c = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(h)
    w1 = w0[-1] - w0
    s0 = np.cumsum(h * c)
    m0 = s0 / np.maximum(w0, 1)
    m1 = (s0[-1] - s0) / np.maximum(w1, 1)
    return float(c[np.argmax(w0 * w1 * (m0 - m1) ** 2)])


def _plain_fft_seconds(path: Path) -> float:
    frames = np.asarray(read_thermogram(path).frames, dtype=np.float64)
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        np.fft.rfft(frames, axis=0)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _cli_row(name: str, truth: str, args: list[str], kind: str) -> str:
    path = THERMO / name
    if not path.is_file():
        return f"| {name} | {truth} | {' '.join(args)} | absent | | | | |"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        t0 = time.perf_counter()
        res = CliRunner().invoke(app, ["analyse", str(path), "--out", str(out), *args])
        seconds = time.perf_counter() - t0
        if res.exit_code != 0:
            return f"| {name} | {truth} | {' '.join(args)} | error: {res.output.strip()} | | | | |"
        summary = json.loads((out / "summary.json").read_text())
        z = np.load(out / "thickness_m.npy")
        flags = np.load(out / "flags.npy")
        defects = np.load(out / "defects.npy")
        score = np.load(out / "defect_score.npy")
    ref_s = _plain_fft_seconds(path)
    reasons = ", ".join(f"{k} {v}" for k, v in summary["thickness"]["reasons"].items())
    if kind == "sim":
        with h5py.File(path, "r") as h5:
            mask = np.asarray(h5["GroundTruth/DefectMask"][()]) > 0
        sound = z[~mask]
        med = np.nanmedian(sound) * 1e3 if np.isfinite(sound).any() else float("nan")
        ok = flags[~mask] == 0
        result = f"sound {med:.4g} mm ({ok.mean():.0%} ok)"
        iou = f"{_iou(defects, mask):.3f} (AUC {_auc(score, mask):.3f})"
        flagged = f"{np.isin(flags[~mask], (1, 2)).mean():.2%}"
    else:
        depths = [np.nanmedian(z[12:20, 32 * t + 12 : 32 * t + 20]) * 1e3 for t in range(3)]
        errs = [d / (t + 1) - 1 for t, d in enumerate(depths)]
        result = (
            "hole centres "
            + " / ".join(f"{d:.3g}" for d in depths)
            + " mm ("
            + " / ".join(f"{e:+.0%}" for e in errs)
            + ")"
        )
        iou, flagged = f"{len(summary['defects']['regions'])} regions", "n/a"
    return (
        f"| {name} | {truth} | `{' '.join(args)}` | {result} | {iou} | {flagged} | {reasons} | "
        f"{seconds:.1f} s ({seconds / ref_s:.0f}x the plain FFT) |"
    )


def _slabs() -> tuple[Thermogram, np.ndarray, tuple[float, ...]]:
    walls = (0.8e-3, 1.5e-3, 2.5e-3, 3.5e-3, 4.5e-3)
    truth = np.concatenate([np.full((6, 6), z) for z in walls], axis=1)
    rate, n_cold, pulse = 20.0, 40, 0.05
    t = (np.arange(n_cold + 1200) - n_cold) / rate
    fwd = adiabatic_slab_forward(4.5e-7, pulse, rise_k=2.0)
    frames = np.zeros((t.size, *truth.shape))
    for z in walls:
        frames[:, truth == z] = np.where(t > 0, fwd(z, np.clip(t, 0, None)), 0.0)[:, None]
    frames += 293.0 + np.random.default_rng(0).normal(0.0, 0.05, frames.shape)
    th = Thermogram.from_frame_rate(
        frames.astype(np.float32), rate, pulse_start_s=n_cold / rate, pulse_s=pulse
    )
    return th, truth, walls


def _slab_rows() -> list[str]:
    th, _, walls = _slabs()
    rows = []
    for method in ("model", "blind"):
        t0 = time.perf_counter()
        res = analyse(th, AnalysisOptionsModel(method=method, diffusivity_m2s=4.5e-7))
        seconds = time.perf_counter() - t0
        z = res.thickness.thickness_m
        errs = [np.median(z[:, 6 * j : 6 * j + 6]) / w - 1 for j, w in enumerate(walls)]
        cells = " | ".join(f"{e * 100:+.2f} %" for e in errs)
        rows.append(f"| {method} | {cells} | {seconds:.2f} s |")
    return rows


def _peer_rows() -> tuple[list[str], list[str]]:
    peer, ext = [], []
    for name in ("Simulation_Data1.hdf5", "example-data2.hdf5"):
        path = THERMO / name
        if not path.is_file():
            peer.append(f"| {name} | absent | | | | |")
            continue
        th = read_thermogram(path)
        mask = th.metadata["defect_mask"] > 0
        seq = cooling_sequence(th, PreprocessOptions(cold_frames=40))
        frames = np.asarray(seq.frames, dtype=np.float64)
        plain = np.angle(np.fft.rfft(frames, axis=0)[1])
        per = ppt(seq.frames, seq.dt_s, PPTOptions(extension="periodic", max_freq_hz=1.0))
        hold = ppt(seq.frames, seq.dt_s, PPTOptions(extension="hold", max_freq_hz=1.0))
        d_per = float(np.abs(np.angle(np.exp(1j * (per.phase[1] - plain)))).max())
        d_hold = np.angle(np.exp(1j * (hold.phase[1] - plain)))
        peer_mask = -plain > _otsu(-plain)
        ours = analyse(th, AnalysisOptionsModel(diffusivity_m2s=float(ALPHA_HOST)))
        peer.append(
            f"| {name} | {1 - _auc(plain, mask):.3f} | {_iou(peer_mask, mask):.3f} | "
            f"{_auc(ours.defects.score, mask):.3f} | {_iou(ours.defects.defects, mask):.3f} | "
            f"{d_per:.1e} |"
        )
        contrast = []
        for image in (per.phase[1], hold.phase[1]):
            contrast.append(float(np.median(image[mask]) - np.median(image[~mask])))
        z = {}
        for extension in ("periodic", "hold"):
            opts = AnalysisOptionsModel(diffusivity_m2s=float(ALPHA_HOST), extension=extension)
            tm = analyse(th, opts).thickness.thickness_m
            z[extension] = np.nanmedian(tm[~mask]) * 1e3 if np.isfinite(tm[~mask]).any() else np.nan
        ext.append(
            f"| {name} | {np.median(np.abs(d_hold)):.3f} ({np.abs(d_hold).max():.3f}) | "
            f"{contrast[0]:+.4f} | {contrast[1]:+.4f} ({contrast[1] / contrast[0] - 1:+.0%}) | "
            f"{z['periodic']:.4g} | {z['hold']:.4g} |"
        )
    return peer, ext


def run() -> str:
    lines = ["## Processing on the shared thermography files (through `thermoplan analyse`)", ""]
    lines += [
        "| file | truth | options | result | defect IoU (AUC) | sound flagged thin/defect | "
        "reasons | time |",
        "|---|---|---|---|---|---|---|---|",
    ]
    lines += [_cli_row(*case) for case in CASES]
    lines += [
        "",
        "Synthetic adiabatic slabs (cosine series, 50 ms pulse, 60 s at 20 Hz, 50 mK), defaults "
        "+ `--diffusivity-m2s 4.5e-7`: median error per wall",
        "",
        "| method | 0.8 mm | 1.5 mm | 2.5 mm | 3.5 mm | 4.5 mm | time |",
        "|---|---|---|---|---|---|---|",
        *_slab_rows(),
    ]
    peer, ext = _peer_rows()
    lines += [
        "",
        "## Peer comparison (pyThermoNDT's plain FFT phase, bin 1 of the cooling, Otsu)",
        "",
        "| file | peer AUC | peer IoU (Otsu) | our score AUC | our defects.npy IoU | "
        "our periodic PPT - plain FFT (max rad) |",
        "|---|---|---|---|---|---|",
        *peer,
        "",
        "## Extension: periodic (plain FFT) vs hold, cooling window",
        "",
        "| file | hold - plain phase, bin 1, median (max) rad | defect contrast periodic (rad) "
        "| hold (change) | model thickness periodic (mm) | hold (mm) |",
        "|---|---|---|---|---|---|",
        *ext,
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(run())
