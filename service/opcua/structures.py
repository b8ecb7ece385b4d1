"""The companion specification's structures, typed as the server reads and writes them.

asyncua makes their classes at run time from the NodeSet's data type definitions
(``load_data_type_definitions``, called by ``service.opcua.model.build_model``): no module
defines them, so each is a Protocol here naming the fields the server reads or writes, with
their types (asyncua's class has more: the optional fields the server leaves at None). The
constructors take those fields by keyword, as the made dataclasses do, so mypy checks every
call; ``check_structures`` confirms, once the NodeSet is loaded, that each made class has them.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
from typing import Literal, Protocol, overload

from asyncua import ua

from service.errors import ServiceError

__all__ = [
    "ISA95JobOrderAndStateDataType",
    "ISA95JobOrderDataType",
    "ISA95JobResponseDataType",
    "ISA95ParameterDataType",
    "ISA95StateDataType",
    "ISA95WorkMasterDataType",
    "check_structures",
    "structure",
]


class ISA95ParameterDataType(Protocol):
    """A parameter: ``ID``, ``Value`` and nested ``Subparameters``."""

    ID: str | None
    Value: ua.Variant
    Subparameters: list[ISA95ParameterDataType] | None

    def __init__(self, *, ID: str = ..., Value: ua.Variant = ...,
                 Subparameters: list[ISA95ParameterDataType] | None = None) -> None: ...  # fmt: skip


class ISA95WorkMasterDataType(Protocol):
    """A work master (a thermoplan job kind) with its parameters."""

    ID: str | None
    Description: ua.LocalizedText | None
    Parameters: list[ISA95ParameterDataType] | None

    def __init__(self, *, ID: str = ..., Description: ua.LocalizedText | None = None,
                 Parameters: list[ISA95ParameterDataType] | None = None) -> None: ...  # fmt: skip


class ISA95JobOrderDataType(Protocol):
    """A job order: its id, its one work master and its parameters."""

    JobOrderID: str | None
    WorkMasterID: list[ISA95WorkMasterDataType] | None
    JobOrderParameters: list[ISA95ParameterDataType] | None

    def __init__(self, *, JobOrderID: str = ...,
                 WorkMasterID: list[ISA95WorkMasterDataType] | None = None,
                 JobOrderParameters: list[ISA95ParameterDataType] | None = None) -> None: ...  # fmt: skip


class ISA95StateDataType(Protocol):
    """One level of a job order's state: its browse path, name and number."""

    BrowsePath: ua.RelativePath
    StateText: ua.LocalizedText
    StateNumber: int

    def __init__(self, *, BrowsePath: ua.RelativePath = ..., StateText: ua.LocalizedText = ...,
                 StateNumber: ua.UInt32 = ...) -> None: ...  # fmt: skip


class ISA95JobOrderAndStateDataType(Protocol):
    """An entry of ``JobOrderList``: the order and its state (state, then substate)."""

    JobOrder: ISA95JobOrderDataType
    State: list[ISA95StateDataType]

    def __init__(self, *, JobOrder: ISA95JobOrderDataType = ...,
                 State: list[ISA95StateDataType] = ...) -> None: ...  # fmt: skip


class ISA95JobResponseDataType(Protocol):
    """A job response: the order's times, state and result data."""

    JobResponseID: str | None
    JobOrderID: str | None
    StartTime: dt.datetime | None
    EndTime: dt.datetime | None
    JobState: list[ISA95StateDataType]
    JobResponseData: list[ISA95ParameterDataType] | None

    def __init__(self, *, JobResponseID: str = ..., JobOrderID: str = ...,
                 StartTime: dt.datetime | None = None, EndTime: dt.datetime | None = None,
                 JobState: list[ISA95StateDataType] = ...,
                 JobResponseData: list[ISA95ParameterDataType] | None = None) -> None: ...  # fmt: skip


_PROTOCOLS = (ISA95ParameterDataType, ISA95WorkMasterDataType, ISA95JobOrderDataType,
              ISA95StateDataType, ISA95JobOrderAndStateDataType, ISA95JobResponseDataType)  # fmt: skip
_Name = Literal["ISA95ParameterDataType", "ISA95WorkMasterDataType", "ISA95JobOrderDataType",
                "ISA95StateDataType", "ISA95JobOrderAndStateDataType", "ISA95JobResponseDataType"]  # fmt: skip
_Class = (type[ISA95ParameterDataType] | type[ISA95WorkMasterDataType]
          | type[ISA95JobOrderDataType] | type[ISA95StateDataType]
          | type[ISA95JobOrderAndStateDataType] | type[ISA95JobResponseDataType])  # fmt: skip


# fmt: off
@overload
def structure(name: Literal["ISA95ParameterDataType"]) -> type[ISA95ParameterDataType]: ...
@overload
def structure(name: Literal["ISA95WorkMasterDataType"]) -> type[ISA95WorkMasterDataType]: ...
@overload
def structure(name: Literal["ISA95JobOrderDataType"]) -> type[ISA95JobOrderDataType]: ...
@overload
def structure(name: Literal["ISA95StateDataType"]) -> type[ISA95StateDataType]: ...
@overload
def structure(name: Literal["ISA95JobOrderAndStateDataType"]) -> type[ISA95JobOrderAndStateDataType]: ...
@overload
def structure(name: Literal["ISA95JobResponseDataType"]) -> type[ISA95JobResponseDataType]: ...
# fmt: on
def structure(name: _Name) -> _Class:
    """The class asyncua made for the structure ``name``: call it with the Protocol's fields,
    or ``isinstance`` a client's value against it."""
    made: _Class = getattr(ua, name)  # the one untyped step: asyncua's run-time namespace
    return made


def check_structures() -> None:
    """Each structure asyncua made has the fields its Protocol names (else the NodeSet is not
    the one the server was written for)."""
    for proto in _PROTOCOLS:
        made = getattr(ua, proto.__name__, None)
        if made is None or not dataclasses.is_dataclass(made):
            raise ServiceError(f"the NodeSet defines no structure {proto.__name__}")
        missing = set(proto.__annotations__) - {f.name for f in dataclasses.fields(made)}
        if missing:
            raise ServiceError(f"the NodeSet's {proto.__name__} lacks {sorted(missing)}")
