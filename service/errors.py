"""The service's exception subtree (under ``api_schemas.errors.ThermoplanError``).

ServiceError
├── JobInputError     a job's inputs (a referenced part, cell, job, thermogram) are unusable
├── JobCancelled      raised inside a job at its next progress report after a cancel
├── RobotAdapterError a robot adapter refused a trajectory or stopped the stream
├── TwinError         the digital twin cannot be built as asked (walls, patches)
├── KeyScopeError     an API key asked for with unknown or no scopes (also a ValueError)
└── StoreError        the store asked for what it cannot do: an unsupported database URL,
                      an artifact name with a path, a state that is not final (a ValueError)
"""

from __future__ import annotations

from api_schemas.errors import ThermoplanError

__all__ = [
    "JobCancelled",
    "JobInputError",
    "KeyScopeError",
    "RobotAdapterError",
    "ServiceError",
    "StoreError",
    "TwinError",
]


class ServiceError(ThermoplanError):
    """Base of every error raised by ``service``."""


class JobInputError(ServiceError):
    """The job's inputs (a referenced part, cell, job or thermogram) cannot be used."""


class JobCancelled(ServiceError):
    """Raised inside a job at its next progress report after a cancel was requested."""


class RobotAdapterError(ServiceError):
    """A robot adapter refused a trajectory (limits) or stopped the stream (safety stop)."""


class TwinError(ServiceError):
    """The digital twin cannot be built as asked (wall thickness per face, FE patches)."""


class KeyScopeError(ServiceError, ValueError):
    """An API key was asked for with no scope or an unknown one."""


class StoreError(ServiceError, ValueError):
    """The store was asked for what it cannot do (an unsupported database URL, an artifact
    name that is not a plain file name, a final state that is not final)."""
