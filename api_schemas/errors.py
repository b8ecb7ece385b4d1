"""The one error root of thermoplan, importable by every package.

Every exception that ``planning``, ``thermal`` or ``service`` raise on purpose derives from
:class:`ThermoplanError`; each layer has its own subtree (``planning.errors``,
``thermal.errors``, ``service.errors``) and the service maps the classes to RFC 9457 problems
in one table (``service.problems.PROBLEM_TYPES``). No logic lives here.

    ThermoplanError
    ├── planning.errors.PlanningError   geometry, robot, cell, coverage, motion, timing
    ├── thermal.errors.ThermalError     laminate, excitation, simulation, thermogram, analysis
    └── service.errors.ServiceError     job inputs, cancellation, robot adapters
"""

from __future__ import annotations

__all__ = ["ContractError", "ThermoplanError"]


class ThermoplanError(Exception):
    """Base of every error thermoplan raises on purpose (a clear message, never a traceback)."""


class ContractError(ThermoplanError, RuntimeError):
    """The project's own parts disagree (a job kind, demo part or model registered in one
    package and not the other): a programming error found at import, never a user's."""
