"""The planning exception tree (drawn in ``planning/__init__``)."""

from api_schemas.errors import ThermoplanError


class PlanningError(ThermoplanError):
    """Base of every error raised by ``planning``."""


class PartError(PlanningError):
    """The part mesh is missing, malformed or implausible for its declared unit."""


class RobotError(PlanningError):
    """Robot model or kinematics failure."""


class UnreachableError(RobotError):
    """No inverse-kinematics solution exists inside the joint limits."""


class CellError(PlanningError):
    """The cell (collision world, placement) cannot be built as specified."""


class CoverageError(PlanningError):
    """View planning cannot proceed (no reachable candidate, nothing visible, solver failed)."""


class SequencingError(PlanningError):
    """Bad ordering input or no feasible tour."""


class MotionError(PlanningError):
    """A collision-free transition could not be planned."""


class TimingError(PlanningError):
    """The time parameterisation cannot honour the limits or waypoints."""
