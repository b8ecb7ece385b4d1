"""The demo's FEMU sequence design: one design for the five Table 2 walls, handed on intact."""

from __future__ import annotations

import pytest

from service.demo.design import PAPER_TIME_PER_VIEW_S, design_sequence
from service.twin.evaluate import TABLE2


@pytest.mark.slow
def test_the_designed_sequence_is_the_femu_optimum_within_table_1() -> None:
    walls = {"seat_tube": 2.64e-3, "head_tube": 4.05e-3, "down_tube": 2.05e-3,
             "top_tube": 2.21e-3, "seat_stay_left": 3.61e-3}  # fmt: skip
    assert set(walls) == {loc.tube for loc in TABLE2}
    seq = design_sequence(walls, budget=17)
    d = seq.femu.design
    assert d is not None and seq.femu.fe_calls <= 17
    c = d.chosen
    # what the motion stage and the twin get is exactly the chosen design
    assert (seq.dwell.pulse_s, seq.dwell.cooling_s) == (c["pulse_s"], c["cooling_s"])
    assert seq.excitation.power_w == c["power_w"] and seq.excitation.pulse_s == c["pulse_s"]
    assert seq.sampling.frame_rate_hz == c["frame_rate_hz"]
    assert seq.sampling.cold_frames == max(1, round(c["frame_rate_hz"]))  # 1 s of cold frames
    assert seq.time_per_view_s == pytest.approx(d.time_per_view_s)
    assert d.paper_time_per_view_s == PAPER_TIME_PER_VIEW_S
    # inside Table 1
    assert 100 <= c["power_w"] <= 500 and 2 <= c["pulse_s"] <= 20 and 5 <= c["frame_rate_hz"] <= 50
