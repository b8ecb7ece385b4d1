"""The ISA-95 Job Control information model in the server's address space.

The OPC Foundation's NodeSet of the companion specification (``NODESET_FILE``, OPC 10031-4
v2.0.0, MIT-licensed, published in the Foundation's UA-Nodeset collection as
``ISA95-JOBCONTROL/opc.ua.isa95-jobcontrol.nodeset2.xml``) is imported as it is, so types,
method arguments, structures and the job order state machine are the specification's own. The
repository does not hold the file: its npm project ``nodeset/`` pins ``node-opcua-nodesets``,
which ships it byte for byte, and ``make nodeset`` installs it where ``DEFAULT_NODESET`` looks (a
checkout); ``thermoplan opcua --nodeset FILE`` or ``THERMOPLAN_OPCUA_NODESET`` (the Docker
image's) name another. This module adds the two objects a client finds by type definition
(``ISA95JobOrderReceiverObjectType``, ``ISA95JobResponseProviderObjectType``) and names the
figures of the specification the server uses (state numbers, return status bits).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from asyncua import Node, Server, ua

from service.errors import ServiceError
from service.opcua.structures import check_structures

__all__ = [
    "DEFAULT_NODESET",
    "ENDED_SUBSTATES",
    "NAMESPACE",
    "NODESET_FILE",
    "RECEIVER_METHODS",
    "STATE_NUMBERS",
    "WRITE_METHODS",
    "Model",
    "ReturnStatus",
    "build_model",
    "code",
]

NAMESPACE = "http://opcfoundation.org/UA/ISA95-JOBCONTROL_V2/"
NODESET_FILE = "opc.ua.isa95-jobcontrol.nodeset2.xml"
# where `make nodeset` (npm ci in nodeset/) puts it in a checkout
DEFAULT_NODESET = (
    Path(__file__).resolve().parents[2]
    / "nodeset/node_modules/node-opcua-nodesets/nodesets"
    / NODESET_FILE
)

# StateNumber of each state of ISA95JobOrderReceiverObjectType (the NodeSet's values).
STATE_NUMBERS = {
    "NotAllowedToStart": 1,
    "AllowedToStart": 2,
    "Running": 3,
    "Interrupted": 4,
    "Ended": 5,
    "Aborted": 6,
}
ENDED_SUBSTATES = {"Completed": 1, "Closed": 2}  # ISA95EndedStateMachineType

# NodeIds (numeric, in the companion namespace) of the NodeSet's types.
_RECEIVER_TYPE, _PROVIDER_TYPE, _STATUS_EVENT_TYPE = 1002, 1003, 1006

RECEIVER_METHODS = ("Store", "StoreAndStart", "Start", "Stop", "Cancel", "Clear", "Pause",
                    "Resume", "Abort", "RevokeStart", "Update")  # fmt: skip
# Methods that change job orders: they need an API key with write scope (reads need read).
WRITE_METHODS = frozenset(RECEIVER_METHODS)


class ReturnStatus:
    """The ReturnStatus bits of OPC 10031-4 Annex B.2 (a UInt64 bit map)."""

    NO_ERROR = 1 << 0
    UNKNOWN_JOB_ORDER_ID = 1 << 1
    INVALID_JOB_ORDER_STATUS = 1 << 3
    UNABLE_TO_ACCEPT_JOB_ORDER = 1 << 4
    INVALID_REQUEST = 1 << 32
    # Implementation-specific (bits 33-63): the station cannot do this command at all (a
    # thermoplan job cannot be paused: its worker has no hold point).
    COMMAND_NOT_SUPPORTED = 1 << 33


@dataclass(frozen=True)
class Model:
    """The nodes the server serves: the two objects, their methods and list variables."""

    idx: int
    receiver: Node
    provider: Node
    methods: dict[str, Node]
    job_order_list: Node
    work_master: Node
    response_list: Node
    request_by_id: Node
    request_by_state: Node
    status_event_type: ua.NodeId


def code(value: int) -> ua.StatusCode:
    """A status code from a ``ua.StatusCodes`` constant."""
    return ua.StatusCode(ua.UInt32(value))


def _nid(identifier: int, idx: int) -> ua.NodeId:
    return ua.NodeId(ua.Int32(identifier), ua.Int16(idx))


async def _child(parent: Node, idx: int, name: str) -> Node:
    return await parent.get_child(f"{idx}:{name}")


async def build_model(server: Server, nodeset: Path) -> Model:
    """Import the NodeSet ``nodeset`` (the companion specification's NodeSet2 XML), register its
    structures and add the receiver and the provider."""
    if not nodeset.is_file():
        raise ServiceError(
            f"the ISA-95 Job Control NodeSet {nodeset} is not a file: run `make nodeset` in the "
            "checkout (npm ci of nodeset/), or give --nodeset FILE (or THERMOPLAN_OPCUA_NODESET), "
            f"the OPC Foundation's {NODESET_FILE} of OPC 10031-4 v2"
        )
    await server.import_xml(str(nodeset))
    idx = await server.get_namespace_index(NAMESPACE)
    await server.load_data_type_definitions()
    check_structures()
    objects = server.nodes.objects
    receiver = await objects.add_object(
        idx, "ISA95JobOrderReceiver", objecttype=_nid(_RECEIVER_TYPE, idx)
    )
    provider = await objects.add_object(
        idx, "ISA95JobResponseProvider", objecttype=_nid(_PROVIDER_TYPE, idx)
    )
    methods = {name: await _child(receiver, idx, name) for name in RECEIVER_METHODS}
    return Model(
        idx=idx,
        receiver=receiver,
        provider=provider,
        methods=methods,
        job_order_list=await _child(receiver, idx, "JobOrderList"),
        work_master=await _child(receiver, idx, "WorkMaster"),
        response_list=await _child(provider, idx, "JobOrderResponseList"),
        request_by_id=await _child(provider, idx, "RequestJobResponseByJobOrderID"),
        request_by_state=await _child(provider, idx, "RequestJobResponseByJobOrderState"),
        status_event_type=_nid(_STATUS_EVENT_TYPE, idx),
    )
