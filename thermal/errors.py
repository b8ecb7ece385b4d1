"""The thermal exception tree (drawn in ``thermal/__init__``)."""

from api_schemas.errors import ThermoplanError


class ThermalError(ThermoplanError):
    """Base of every error raised by ``thermal``."""


class LaminateError(ThermalError):
    """Layer properties missing or non-physical."""


class ExcitationError(ThermalError):
    """Lamp power, pulse, lag or footprint out of the allowed range."""


class SimulationError(ThermalError):
    """A model or its sampling cannot be run as asked."""


class ThermogramError(ThermalError):
    """A thermal sequence is malformed (shape, NaN, frame rate, units)."""


class ReadError(ThermogramError):
    """A thermogram file is missing, truncated or of an unknown layout."""


class AnalysisError(ThermalError):
    """PPT, thickness estimation or mapping cannot proceed."""
