"""Errors of the part registration."""

from planning.errors import PlanningError

__all__ = ["RegistrationError", "ScanMismatchError"]


class RegistrationError(PlanningError):
    """A scan cannot be read or registered (bad file, too few points, bad options)."""


class ScanMismatchError(RegistrationError):
    """The scan does not match the part: after registration too few scan points lie on the
    mesh, or they lie too far from it."""
