"""Choose a robot adapter by name (configuration): ``rsi`` (UDP server) or ``sim``."""

from __future__ import annotations

from api_schemas.kinds.execute import RsiOptionsModel
from planning.robot import JointLimits
from service.errors import RobotAdapterError
from service.robot.execution import RobotAdapter
from service.robot.rsi import RsiAdapter, parse_address
from service.robot.sim import SimAdapter

__all__ = ["ADAPTERS", "make_adapter"]

ADAPTERS = ("rsi", "sim")


def make_adapter(
    name: str, limits: JointLimits, options: RsiOptionsModel, bind: str = "0.0.0.0:49152"
) -> RobotAdapter:
    """The adapter ``name`` (one of ADAPTERS); ``bind`` is ``HOST:PORT`` for ``rsi``."""
    if name == "rsi":
        return RsiAdapter(limits, options, parse_address(bind))
    if name == "sim":
        return SimAdapter(limits, options)
    raise RobotAdapterError(f"robot adapter {name!r} unknown; allowed: {', '.join(ADAPTERS)}")
