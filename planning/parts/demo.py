"""The registry of built-in demo parts: the one place that maps a demo name to its maker.

The names are the API contract's ``api_schemas.parts.DemoPartName``; the CLI (``demo:NAME``)
and the service (``{"demo": NAME}``) both resolve them here. Parts are cached per process:
building the bicycle frame takes ~1 s and every caller gets the same immutable ``Part``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import get_args

from api_schemas.errors import ContractError
from api_schemas.parts import DemoPartName
from planning.errors import PartError
from planning.parts.bicycle import bicycle_frame
from planning.parts.part import Part
from planning.parts.shapes import plate, tube

__all__ = ["DEMO_PARTS", "demo_part", "demo_part_names"]

DEMO_PARTS: dict[str, Callable[[], Part]] = {
    "bicycle-frame": bicycle_frame,
    "plate": plate,
    "tube": tube,
}
if set(DEMO_PARTS) != set(get_args(DemoPartName)):  # pragma: no cover - a contract mismatch
    raise ContractError("planning.parts.DEMO_PARTS and api_schemas.parts.DemoPartName differ")


def demo_part_names() -> tuple[str, ...]:
    """The demo part names, in the contract's order."""
    return tuple(get_args(DemoPartName))


@cache
def demo_part(name: str) -> Part:
    """The demo part ``name`` (built once per process).

    Raises
    ------
    PartError
        ``name`` is not a demo part (the message lists the allowed names).
    """
    if name not in DEMO_PARTS:
        raise PartError(f"unknown demo part {name!r}; allowed: {', '.join(demo_part_names())}")
    return DEMO_PARTS[name]()
