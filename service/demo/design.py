"""The demo's excitation design: FEMU (``thermal.femu``) chooses one lamp power, pulse, frame
rate and cooling record for all five Table 2 walls, the shortest sequence whose simulated
thermograms give every wall within 0.1 mm; the motion plan dwells that long and the digital
twin records that sequence."""

from __future__ import annotations

from dataclasses import dataclass

from api_schemas.kinds.femu import FemuResultModel, FemuSpecModel
from api_schemas.motion import DwellModel
from api_schemas.thermal import ExcitationModel, SamplingModel
from service.twin.evaluate import TABLE2
from thermal.femu.problem import run_femu

__all__ = ["PAPER_TIME_PER_VIEW_S", "DesignedSequence", "design_sequence"]

PAPER_TIME_PER_VIEW_S = 26.0  # 1 s cold frames + 5 s pulse + 20 s cooling
_COLD_S = 1.0  # the paper's 40 frames at 40 Hz, kept as a time whatever the frame rate
# Table 1 bounds (power, pulse, frame rate) and the cooling record between a short and the
# paper's
_BOUNDS = {
    "power_w": (100.0, 500.0),
    "pulse_s": (2.0, 20.0),
    "frame_rate_hz": (5.0, 50.0),
    "cooling_s": (5.0, 30.0),
}


@dataclass(frozen=True)
class DesignedSequence:
    """The chosen sequence as the motion stage (dwell) and the twin (excitation, sampling)
    take it, and the FEMU run that chose it."""

    dwell: DwellModel
    excitation: ExcitationModel
    sampling: SamplingModel
    femu: FemuResultModel

    @property
    def time_per_view_s(self) -> float:
        return self.dwell.cold_frames_s + self.dwell.pulse_s + self.dwell.cooling_s


def design_sequence(
    nominal_walls_m: dict[str, float], budget: int, seed: int = 0
) -> DesignedSequence:
    """FEMU design shared by the Table 2 walls (``tube -> nominal wall`` in m)."""
    targets = [nominal_walls_m[loc.tube] for loc in TABLE2]
    spec = FemuSpecModel.model_validate(
        {
            "laminate": {"preset": "paper_cfrp", "thickness_m": targets[0]},
            "model": "quadrupole",
            "mode": "design",
            "parameters": {k: list(v) for k, v in _BOUNDS.items()},
            "target_thickness_m": targets,
            "budget": budget,
            "seed": seed,
        }
    )
    result = run_femu(spec)
    assert result.design is not None  # design mode always reports its chosen design
    c = result.design.chosen
    rate = float(c["frame_rate_hz"])
    return DesignedSequence(
        dwell=DwellModel(cold_frames_s=_COLD_S, pulse_s=c["pulse_s"], cooling_s=c["cooling_s"]),
        excitation=ExcitationModel(power_w=c["power_w"], pulse_s=c["pulse_s"]),
        sampling=SamplingModel(
            frame_rate_hz=rate,
            duration_s=c["pulse_s"] + c["cooling_s"],
            cold_frames=max(1, round(_COLD_S * rate)),
        ),
        femu=result,
    )
