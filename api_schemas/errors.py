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

__all__ = ["ThermoplanError"]


class ThermoplanError(Exception):
    """Base of every error thermoplan raises on purpose (a clear message, never a traceback)."""
