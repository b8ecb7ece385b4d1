"""The digital twin of the IR camera: what it records at a pose (``service.virtual.twin``)."""

from __future__ import annotations

from pydantic import ConfigDict, Field, model_validator

from api_schemas.common import Frozen
from api_schemas.lamp import LampBeamModel, LampModel
from api_schemas.rules import all_of
from api_schemas.thermal import BoundaryModel, ExcitationModel, SamplingModel

__all__ = ["TwinOptionsModel"]

# The twin's excitation: the lamp's beam or none, and no fixed flux (the validator's rule).
_A_LAMP_BEAM = {
    "properties": {
        "excitation": {
            "properties": {
                "absorbed_flux_w_m2": {"type": "null"},
                "footprint": {
                    "anyOf": [
                        {"type": "null"},
                        {"required": ["kind"], "properties": {"kind": {"const": "beam"}}},
                    ]
                },
            }
        }
    }
}


class TwinOptionsModel(Frozen):
    """How the twin synthesises a pose's thermogram: the sequence, the losses, the sensor."""

    model_config = ConfigDict(json_schema_extra=all_of(_A_LAMP_BEAM))

    excitation: ExcitationModel = Field(
        default_factory=ExcitationModel,
        description="Lamp power, pulse, lag, beam (footprint: the lamp's beam, kind 'beam', "
        "placed on the tool) and absorbed fraction.",
    )
    sampling: SamplingModel = Field(
        default_factory=SamplingModel, description="Frame rate, record length, cold frames."
    )
    boundary: BoundaryModel = Field(
        default_factory=BoundaryModel, description="Convection and radiation losses, ambient."
    )
    # The paper's uncooled microbolometer (NETD ~50 mK).
    netd_k: float = Field(default=0.05, ge=0, description="Sensor noise, 1 sigma per pixel, K.")
    # 640 x 512 at 4 x 4 binning is 160 x 128 px of ~2.8 mm at 0.5 m: a 26 s record at 40 Hz
    # is then 85 MB of float32 per pose instead of 1.4 GB, and still resolves 12 mm defects.
    pixel_binning: int = Field(
        default=4,
        ge=1,
        le=64,
        description="Sensor pixels averaged into one twin pixel (each axis).",
    )
    seed: int = Field(default=0, ge=0, description="Seed of the sensor noise.")

    @model_validator(mode="after")
    def _a_lamp_beam(self) -> TwinOptionsModel:
        exc = self.excitation
        if exc.absorbed_flux_w_m2 is not None or not (
            exc.footprint is None or isinstance(exc.footprint, LampBeamModel)
        ):
            raise ValueError(
                "excitation: the twin places the lamp's beam on the tool; give footprint "
                "kind 'beam' (or none: the contract lamp's) and no absorbed_flux_w_m2"
            )
        return self

    @property
    def lamp(self) -> LampModel:
        """The lamp the twin lights with (power, lag and beam of ``excitation``)."""
        exc = self.excitation
        beam = exc.footprint if isinstance(exc.footprint, LampBeamModel) else LampBeamModel()
        return LampModel(power_w=exc.power_w, lag_s=exc.lag_s, beam=beam)

    @property
    def binned_netd_k(self) -> float:
        """Noise (1 sigma, K) of one twin pixel: the mean of ``pixel_binning^2`` sensor pixels
        with independent noise of ``netd_k`` each is ``netd_k / pixel_binning``."""
        return self.netd_k / self.pixel_binning
