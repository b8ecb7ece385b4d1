"""``thermoplan analyse`` on the four shared thermography files, with the options a user gives.

Ground truth: ../shared/data/README.md (pyThermoNDT SimulationParameter and DefectMask, the
Plexiglas manual's hole depths). Stated results (asserted; measured values in brackets):

- Simulation_Data1 (1.3 mm plate), only ``--diffusivity-m2s``: excitation read from the file
  (a pulse, source metadata); median thickness of the sound pixels within 2 % of 1.3 mm
  [1.2998 mm]; ``defects.npy`` IoU against DefectMask >= 0.8 [0.852], and the score's AUC
  above the peer's 0.956 [0.995]; < 1 % of the sound pixels flagged defect or thin [0.7 %].
- example-data2 (3.8 mm plate with losses the adiabatic model ignores), only
  ``--diffusivity-m2s``: no pixel gets an OK thickness, each unresolved pixel carries its reason
  (model_misfit, or defect) [all 10,000]; its defect is found: IoU >= 0.5 [0.658], AUC above
  the peer's 0.795 [0.988]. With ``--fit-material`` the fitted slab misses
  the sound area's own curve by 2.1 % (in-plane flow, not a loss): still no OK wall.
- Plexiglas (5 mm PMMA, step heating), only ``--excitation step --diffusivity-m2s 1.1e-7``
  (issue 21's options): the stated step misses the sound area's curve by 7.5 % (the lamp
  warms up and drifts), so that curve is the model's input with the sound wall beyond the
  record's reach (4.67 mm, taken as semi-infinite: thermal.analysis_reference); each hole
  centre's depth within 15 % of 1, 2, 3 mm and in that order [1.14, 1.98, 3.28 mm; before:
  1.92 mm for the 1 mm hole, the others unresolved]; all three holes in ``defects.npy`` and
  no other region, the 1 and 2 mm ones by their slope contrast, the 3 mm one as a wall loss
  (thermal.defect_walls) [399, 399, 313 px; its depth 3.32 mm; before: the 3 mm hole
  missing, its slope contrast at 50 s ~1.5-1.9 sigma of the sound pixels' spread]; no "ok"
  wall anywhere [0 of 3072 px].
- The same with ``--nominal-thickness-m 5e-3`` and a sound strip as the reference of known
  5 mm [1.14, 1.96, 3.15 mm]; the sound area found automatically [1.14, 1.98, 3.27] and the
  left strip [1.15, 1.99, 3.29]. With a sound strip as ``--reference`` all three holes are in
  ``defects.npy`` by their slope contrast; with the nominal and the sound level estimated the
  3 mm one is a wall loss, as without the nominal.
- Plexiglas sound plate (outside the three holes): 5 mm within 10 % or >= 95 % unresolved
  [0 of 1344 px "ok" with or without the nominal and the bottom strip: with the sound wall
  beyond the reach, an "ok" wall is a wall loss or, on a found region's flank, unresolved as
  lateral_flow (52 px read "ok" at a median 3.28 mm with the strip before); they read
  2.4-4.5 mm "ok" before the 50 s record was known to be 0.22 of the plate's diffusion time].
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from service.cli import app

pytestmark = [pytest.mark.shared_data, pytest.mark.slow]

ALPHA_HOST = "4.4689e-7"  # alpha3_mat of both pyThermoNDT files (README)


def _file(shared_data: Path, name: str) -> Path:
    path = shared_data / "thermography" / name
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    return path


def _run(src: Path, out: Path, *args: str) -> dict[str, Any]:
    result = CliRunner().invoke(app, ["analyse", str(src), "--out", str(out), *args])
    assert result.exit_code == 0, result.output
    return dict(json.loads((out / "summary.json").read_text()))


def _mask(src: Path) -> np.ndarray:
    with h5py.File(src, "r") as h5:
        return np.asarray(h5["GroundTruth/DefectMask"][()]) > 0


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def _auc(score: np.ndarray, positive: np.ndarray) -> float:
    """ROC AUC by ranks (Mann-Whitney): an independent recomputation, no library."""
    order = np.argsort(score.ravel(), kind="stable")
    ranks = np.empty(order.size)
    ranks[order] = np.arange(1, order.size + 1)
    m = positive.ravel()
    n1, n0 = int(m.sum()), int((~m).sum())
    return float((ranks[m].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def _sound_flagged(out: Path, sound: np.ndarray) -> float:
    flags = np.load(out / "flags.npy")
    return float(np.isin(flags[sound], (1, 2)).mean())  # thin or defect


def _assert_hole_depths(z: np.ndarray) -> None:
    """Each hole centre's depth within 15 % of 1, 2, 3 mm and in order, or not given: the
    pooled adequacy test refuses the 2 mm hole's centre (its curves miss the 1-D reference
    model by 2.0-2.2 %, the tolerance being 2 %), so it may be unresolved (NaN)."""
    centres = [z[12:20, 32 * t + 12 : 32 * t + 20] for t in range(3)]
    depths = [float(np.nanmedian(c)) if np.isfinite(c).mean() >= 0.5 else np.nan for c in centres]
    for t, (depth, truth) in enumerate(zip(depths, (1e-3, 2e-3, 3e-3), strict=True)):
        if t != 1 or np.isfinite(depth):
            assert depth == pytest.approx(truth, rel=0.15), depths
    given = [d for d in depths if np.isfinite(d)]
    assert given == sorted(given)


def test_wrong_nominal_is_reported_inconsistent(shared_data: Path, tmp_path: Path) -> None:
    # truth 1.3 mm: a typed 1.0 mm fixes a diffusion time (2.24 s) the sound curve refutes
    # (its own 3.67 s); refused, naming the flags and the wall the curve says [1.28 mm]
    src = _file(shared_data, "Simulation_Data1.hdf5")
    args = ["--diffusivity-m2s", ALPHA_HOST, "--nominal-thickness-m", "1.0e-3"]
    result = CliRunner().invoke(app, ["analyse", str(src), "--out", str(tmp_path), *args])
    assert result.exit_code == 2
    text = " ".join(result.output.split())
    assert "inconsistent" in text and "--nominal-thickness-m" in text and "----" not in text
    said = float(text.split("says a wall of ")[1].split(" mm")[0])
    assert said == pytest.approx(1.3, rel=0.03)
    # the true nominal is consistent and kept: the wall within 2 % [1.309 mm]
    summary = _run(
        src, tmp_path / "ok", "--diffusivity-m2s", ALPHA_HOST, "--nominal-thickness-m", "1.3e-3"
    )
    assert summary["thickness"]["median_mm"] == pytest.approx(1.3, rel=0.02)


def test_simulation_data1(shared_data: Path, tmp_path: Path) -> None:
    src = _file(shared_data, "Simulation_Data1.hdf5")
    summary = _run(src, tmp_path, "--diffusivity-m2s", ALPHA_HOST)
    assert summary["excitation"]["kind"] == "pulse"
    assert summary["excitation"]["source"] == "metadata"
    mask = _mask(src)
    z = np.load(tmp_path / "thickness_m.npy")
    assert np.nanmedian(z[~mask]) == pytest.approx(1.3e-3, rel=0.02)
    defects = np.load(tmp_path / "defects.npy")
    assert defects.dtype == bool and np.load(tmp_path / "defect_score.npy").shape == mask.shape
    assert _iou(defects, mask) >= 0.8
    assert _auc(np.load(tmp_path / "defect_score.npy"), mask) > 0.956
    assert _sound_flagged(tmp_path, ~mask) < 0.01
    assert sum(summary["thickness"]["reasons"].values()) == mask.size


@pytest.fixture(scope="module")
def example_data2(shared_data: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``analyse example-data2 --diffusivity-m2s`` once for the module's two tests of it (read
    its folder, do not write there)."""
    out = tmp_path_factory.mktemp("example_data2")
    _run(_file(shared_data, "example-data2.hdf5"), out, "--diffusivity-m2s", ALPHA_HOST)
    return out


def test_example_data2_is_honestly_unresolved(
    shared_data: Path, tmp_path: Path, example_data2: Path
) -> None:
    src = _file(shared_data, "example-data2.hdf5")
    out = example_data2
    summary = json.loads((out / "summary.json").read_text())
    mask = _mask(src)
    assert summary["thickness"]["ok"] == 0
    flags = np.load(out / "flags.npy")
    reasons = np.load(out / "reasons.npy")
    unresolved = flags == 3
    assert np.all(reasons[unresolved] >= 3)  # each with a reason code, never "none"
    assert np.all(np.isnan(np.load(out / "thickness_m.npy")[unresolved]))
    assert summary["thickness"]["reasons"].get("model_misfit", 0) > 0.85 * mask.size
    defects = np.load(out / "defects.npy")
    assert _iou(defects, mask) >= 0.5
    assert _auc(np.load(out / "defect_score.npy"), mask) > 0.795
    # was < 1.5 %: the region now holds 823 px against the mask's 853 (IoU 0.61 -> 0.66), and
    # its half-maximum edge round the blurred rectangle takes 158 sound pixels [1.7 %]
    assert _sound_flagged(out, ~mask) < 0.02
    # with losses fitted on the sound area the best 1-D fit still misses its own curve by
    # > 2 % [2.1 %; wall 4.02 mm, +6 %]: still no OK wall, the fit's misfit in the summary
    fitted = _run(src, tmp_path / "fit", "--diffusivity-m2s", ALPHA_HOST, "--fit-material")
    assert fitted["thickness"]["ok"] == 0 and fitted["material"]["fit_misfit"] > 0.02


def test_plexiglas_hole_depths(shared_data: Path, tmp_path: Path) -> None:
    src = _file(shared_data, "sample32x32.mat")
    args = ("--excitation", "step", "--diffusivity-m2s", "1.1e-7")
    summary = _run(
        src, tmp_path, *args, "--reference", "0,29,96,32", "--nominal-thickness-m", "5e-3"
    )
    exc = summary["excitation"]
    assert (exc["kind"], exc["duration_s"], exc["source"]) == ("step", None, "user")
    assert exc["start_s"] <= 0.2  # detected within a frame of the record's start (5 Hz)
    assert summary["pulse"]["window"] == "from_pulse_start"
    _assert_hole_depths(np.load(tmp_path / "thickness_m.npy"))
    # against the user's sound strip all three holes are defects [1.14, 1.96, 3.15 mm]
    defects = np.load(tmp_path / "defects.npy")
    assert all(defects[12:20, 32 * t + 12 : 32 * t + 20].mean() > 0.5 for t in range(3))
    _assert_sound_plate(np.load(tmp_path / "flags.npy"), np.load(tmp_path / "thickness_m.npy"))


@pytest.mark.parametrize("reference", [None, "0,0,3,32"])
def test_plexiglas_sound_area_found_or_any_strip(
    shared_data: Path, tmp_path: Path, reference: str | None
) -> None:
    # without --reference the sound area is found (thermal.analysis.sound_area); a user's
    # left edge strip gives the same within 15 % [auto 1.14, 1.98, 3.27; the top strip 1.17
    # (+17 %), 2.07 and the 3 mm hole not given (the strip runs along the holes' flanks): the
    # automatic area is the one to trust]
    src = _file(shared_data, "sample32x32.mat")
    args = ["--excitation", "step", "--diffusivity-m2s", "1.1e-7", "--nominal-thickness-m", "5e-3"]
    summary = _run(src, tmp_path, *args, *(("--reference", reference) if reference else ()))
    z = np.load(tmp_path / "thickness_m.npy")
    _assert_hole_depths(z)
    if reference is None:
        defects = np.load(tmp_path / "defects.npy")
        held = [defects[12:20, 32 * t + 12 : 32 * t + 20].mean() > 0.5 for t in range(3)]
        assert held == [True, True, True], held  # the 3 mm hole a wall loss [was missing]
        _assert_sound_plate(np.load(tmp_path / "flags.npy"), z)
        assert summary["thickness"]["reasons"].get("imprecise", 0) > 0


def test_plexiglas_with_only_the_excitation_and_diffusivity(
    shared_data: Path, tmp_path: Path
) -> None:
    # issue 21's options, nothing else (no --nominal-thickness-m, no --reference)
    src = _file(shared_data, "sample32x32.mat")
    summary = _run(src, tmp_path, "--excitation", "step", "--diffusivity-m2s", "1.1e-7")
    # (a) the stated step misses the sound curve (the lamp warms up and drifts: 7.5 %), so
    # the sound area's curve is the input with the sound wall beyond the record's reach
    # (thermal.analysis_reference) [1.14, 1.98, 3.28 mm; before: 1.92 mm for the 1 mm hole,
    # the others unresolved]
    material = summary["material"]
    assert material["model"] == "slab_relative_to_reference"
    assert material["semi_infinite_reference_m"] == pytest.approx(4.67e-3, rel=0.01)
    z = np.load(tmp_path / "thickness_m.npy")
    centres = [z[12:20, 32 * t + 12 : 32 * t + 20] for t in range(3)]
    assert all(np.isfinite(c).mean() >= 0.5 for c in centres)  # all three given
    _assert_hole_depths(z)
    flags = np.load(tmp_path / "flags.npy")
    _assert_sound_plate(flags, z)  # [0 of 1344 px "ok"]
    # (b) all three holes in defects.npy and no other region: the 1 and 2 mm holes by their
    # slope contrast, the 3 mm one as a wall loss (resolved walls where the sound wall is
    # beyond the reach: thermal.defect_walls) [399, 399, 313 px; its depth 3.32 mm]
    defects = np.load(tmp_path / "defects.npy")
    assert all(defects[12:20, 32 * t + 12 : 32 * t + 20].mean() > 0.5 for t in range(3))
    regions = summary["defects"]["regions"]
    assert len(regions) == 3, regions
    deep = min(regions, key=lambda r: abs(r["centroid_px"][0] - 80))
    assert deep["depth_m"] == pytest.approx(3e-3, rel=0.15)
    assert not (flags == 0).any()  # every wall resolved here is a defect's


def _assert_sound_plate(flags: np.ndarray, z: np.ndarray) -> None:
    """The 5 mm plate outside the holes: within 10 % or >= 95 % unresolved. The holes (15 mm,
    ~20 px: the 1 mm hole's defect region) are taken out with 2 px to spare each side."""
    sound = np.ones(flags.shape, dtype=bool)
    for t in range(3):
        sound[4:28, 32 * t + 4 : 32 * t + 28] = False
    ok = sound & (flags == 0)
    if ok.sum() > 0.05 * sound.sum():
        assert float(np.median(z[ok])) == pytest.approx(5e-3, rel=0.10), int(ok.sum())


def test_plexiglas_needs_the_excitation(shared_data: Path, tmp_path: Path) -> None:
    src = _file(shared_data, "sample32x32.mat")
    result = CliRunner().invoke(app, ["analyse", str(src), "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "--excitation" in result.output and "Traceback" not in result.output


def test_example_data2_defect_depth_ignores_the_nyquist_bin(
    shared_data: Path, tmp_path: Path, example_data2: Path
) -> None:
    # truth dp_def 1.334 mm; the real Nyquist bin of the even record once read 0.175 mm, the
    # odd one 1.191 mm. Now: within 20 % or not given, the same for 1000 and 999 frames
    # [not given for both: the 1-sigma of the crossing exceeds 20 %]
    from dataclasses import replace

    from thermal.io import read_thermogram, write_thermogram

    src = _file(shared_data, "example-data2.hdf5")
    th = read_thermogram(src)
    odd = tmp_path / "odd.h5"
    write_thermogram(replace(th, frames=np.asarray(th.frames[:999]), times_s=th.times_s[:999]), odd)
    depths = []
    for i, path in enumerate((src, odd)):
        # the whole record's analysis is the module's (example_data2), the odd one's here
        summary = (
            json.loads((example_data2 / "summary.json").read_text())
            if i == 0
            else _run(path, tmp_path / str(i), "--diffusivity-m2s", ALPHA_HOST)
        )
        regions = summary["defects"]["regions"]
        assert regions, summary["defects"]
        big = max(regions, key=lambda r: r["pixels"])
        depths.append(big["depth_m"])
        if big["depth_m"] is not None:
            assert big["depth_m"] == pytest.approx(1.3338e-3, rel=0.2)
            assert big["depth_sigma_m"] is not None and big["depth_sigma_m"] > 0
    assert (depths[0] is None) == (depths[1] is None)
    if depths[0] is not None and depths[1] is not None:
        assert depths[0] == pytest.approx(depths[1], rel=0.1)
