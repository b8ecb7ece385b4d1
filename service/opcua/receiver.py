"""ISA-95 job orders on the thermoplan store: the job order state machine mapped onto jobs.

A job order is a ``job_order`` resource in the same store as the REST API's jobs. Stored, it
is ``NotAllowedToStart``; ``Start`` creates its thermoplan job (``POST /v1/jobs`` would make
the same record), and from then on its state is the job's:

===================  =========================================================
thermoplan job       ISA-95 job order state
===================  =========================================================
queued               AllowedToStart (waiting for a worker)
running              Running
succeeded            Ended (substate Completed)
cancelled by Stop    Ended (substate Completed: stopped early)
failed, cancelled    Aborted
===================  =========================================================

``Cancel`` before a start, or of a queued job, aborts the order; ``RevokeStart`` withdraws a
queued job (the order is NotAllowedToStart again); ``Clear`` takes an ended or aborted order
off the list (the record stays, for traceability). A thermoplan job has no hold point, so
``Pause`` and ``Resume`` answer the implementation-specific "command not supported" bit.
Everything here is synchronous store access; the server calls it in a thread.
"""

from __future__ import annotations

import json
import re
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from api_schemas.kinds import kind_models
from api_schemas.kinds._base import JobRequestBase
from api_schemas.verdict import LimitsModel
from service.errors import ServiceError
from service.jobs.admission import admission_errors
from service.opcua.model import ReturnStatus
from service.store import JobRecord, JobStore

__all__ = [
    "RESOURCE",
    "TRACE_PARAMETERS",
    "WORK_MASTERS",
    "JobOrderError",
    "OrderView",
    "admitted",
    "command",
    "list_orders",
    "order_view",
    "request_of",
    "store_order",
    "update_order",
    "view_of",
]

RESOURCE = "job_order"
# the types of job order parameters (an Int64 given for a Double is taken as the float)
Scalar = str | float | bool
_STORED = re.compile(r"^[0-9a-f]{64}$")  # a stored part's id (api_schemas.parts.StoredPartRef)
TRACE_PARAMETERS = {"SerialNumber": ("Serial number of the part", str, "serial_number"),
          "OrderID": ("The MES order id (default: the JobOrderID)", str, "order_id"),
          "Station": ("The station", str, "station"),
          "Operator": ("The operator", str, "operator")}  # fmt: skip
# Work master -> (job kind, its own parameters: ID -> (description, type, request field)).
# A field "criteria.<name>" is a whole-part limit; "options.<name>" a diagnostic option.
WORK_MASTERS: dict[str, tuple[str, dict[str, tuple[str, type[Scalar], str]]]] = {
    "Inspection": (
        "measured_inspection",
        {
            "Part": ("The part: 'bicycle-frame' (the demo frame) or the id of a part "
                     "uploaded with POST /v1/parts", str, "part"),
            "NominalWallM": ("The nominal wall of a stored part, m (required with one)", float,
                             "nominal_wall_m"),
            "Quick": ("Coarse fidelity (minutes; the tests' setting)", bool, "quick"),
            "TwinDefect": ("The twin hides the demo delamination (default true)", bool,
                           "twin_defect"),
            "Femu": ("FEMU sequence design and material fit (default true)", bool, "femu"),
            "AcceptanceCriteria": ("AcceptanceCriteriaModel as JSON (part, regions)", str,
                                   "criteria"),
            **{
                name: (f"Whole-part limit {name} (SI; see AcceptanceCriteria)", float,
                       f"criteria.{name}")
                for name in LimitsModel.model_fields
            },
        },
    ),
    # the station's smoke test: a job that only reports progress (commissioning an MES link)
    "Diagnostic": (
        "diagnostic",
        {
            "DurationS": ("Wall time of the job, s (0..60)", float, "options.duration_s"),
            "Fail": ("End the job with a failure", bool, "options.fail"),
        },
    ),
}  # fmt: skip


class JobOrderError(ServiceError):
    """A job order that cannot become a thermoplan job (answered with a Bad status code)."""


@dataclass(frozen=True)
class OrderView:
    """A job order with its state now: ``state`` an ISA-95 state name, ``substate`` the
    Ended substate (or None), ``job`` its thermoplan job (None before Start)."""

    body: dict[str, Any]
    state: str
    substate: str | None
    job: JobRecord | None


def _typed(name: str, value: object, kind: type[Scalar]) -> Scalar:
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        raise JobOrderError(f"parameter {name}: expected {kind.__name__}, got {value!r}")
    return value


def _criteria(text: str | None, limits: dict[str, Any]) -> dict[str, Any]:
    try:
        given = {} if text is None else json.loads(text)
    except json.JSONDecodeError as exc:
        raise JobOrderError(f"parameter AcceptanceCriteria: not JSON ({exc})") from None
    if not isinstance(given, dict):
        raise JobOrderError("parameter AcceptanceCriteria: a JSON object")
    return {**given, "part": {**given.get("part", {}), **limits}}


def request_of(job_order_id: str, work_master: str, params: dict[str, Any]) -> JobRequestBase:
    """The thermoplan request of a job order (parameters by ID, values as Python scalars)."""
    if work_master not in WORK_MASTERS:
        raise JobOrderError(f"WorkMasterID {work_master!r}: known are {sorted(WORK_MASTERS)}")
    kind, own = WORK_MASTERS[work_master]
    spec = {**TRACE_PARAMETERS, **own}
    body: dict[str, Any] = {"kind": kind, "order_id": job_order_id}
    nested: dict[str, dict[str, Any]] = {"criteria": {}, "options": {}}
    text = None
    for name, value in params.items():
        if name not in spec:
            raise JobOrderError(f"parameter {name!r}: {work_master} takes {sorted(spec)}")
        _, typ, target = spec[name]
        v = _typed(name, value, typ)
        if target == "criteria" and isinstance(v, str):
            text = v
        elif "." in target:
            group, key = target.split(".")
            nested[group][key] = v
        elif target == "part":
            body["part"] = {"part_id": v} if isinstance(v, str) and _STORED.match(v) else v
        else:
            body[target] = v
    if kind == "measured_inspection":
        body["criteria"] = _criteria(text, nested["criteria"])
    elif nested["options"]:
        body["options"] = nested["options"]
    try:
        return kind_models()[kind].request.model_validate(body)  # type: ignore[return-value]
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise JobOrderError(f"job order {job_order_id}: {where}: {first['msg']}") from None


def admitted(store: JobStore, job_order_id: str, request: JobRequestBase) -> None:
    """The REST API's submit rules (``service.jobs.admission``: a stored part that exists,
    ...); a broken one is a JobOrderError (nothing is stored)."""
    errors = admission_errors(request, store)
    if errors:
        where = ".".join(str(p) for p in errors[0]["loc"][1:])
        raise JobOrderError(f"job order {job_order_id}: {where}: {errors[0]['msg']}")


def store_order(store: JobStore, job_order_id: str, work_master: str, params: list[dict[str, Any]],
                request: JobRequestBase, start: bool) -> int:  # fmt: skip
    """Store a (validated) job order; start it too with ``start``. ReturnStatus bits."""
    admitted(store, job_order_id, request)
    body = {
        "job_order_id": job_order_id,
        "work_master": work_master,
        "parameters": params,
        "request": request.model_dump(mode="json"),
        "state": "NotAllowedToStart",
        "job_id": None,
        "stop_requested": False,
        "cleared": False,
        "stored_at": time.time(),
    }
    _, created = store.put_resource(RESOURCE, job_order_id, body)
    if not created:
        return ReturnStatus.UNABLE_TO_ACCEPT_JOB_ORDER  # the ID is taken
    return command(store, "Start", job_order_id) if start else ReturnStatus.NO_ERROR


def order_view(store: JobStore, body: dict[str, Any]) -> OrderView:
    """The order's state now (from its job once started)."""
    return view_of(body, None if body["job_id"] is None else store.get_job(body["job_id"]))


def view_of(body: dict[str, Any], job: JobRecord | None) -> OrderView:
    """The state of the order ``body`` whose job (None before Start) is ``job``."""
    if job is None:
        return OrderView(body, body["state"], None, None)
    state = {"queued": "AllowedToStart", "running": "Running", "succeeded": "Ended"}.get(
        job.state, "Ended" if body["stop_requested"] else "Aborted"
    )
    return OrderView(body, state, "Completed" if state == "Ended" else None, job)


def list_orders(store: JobStore, limit: int = 1000) -> list[OrderView]:
    """The orders not cleared, oldest first."""
    rows = store.list_resources(RESOURCE, before_seq=None, limit=limit)
    return [order_view(store, r.body) for r in reversed(rows) if not r.body["cleared"]]


def _start(store: JobStore, v: OrderView) -> dict[str, Any]:
    rec = store.create_job(uuid.uuid4().hex, v.body["request"]["kind"], v.body["request"], None)
    return {"job_id": rec.id, "state": "AllowedToStart"}


def _cancel_job(store: JobStore, v: OrderView) -> dict[str, Any]:
    if v.job is not None:
        store.request_cancel(v.job.id)
    return {}


# command -> (states it applies in, what it does to the stored body)
_COMMANDS: dict[str, tuple[frozenset[str], Callable[[JobStore, OrderView], dict[str, Any]]]] = {
    "Start": (frozenset({"NotAllowedToStart"}), _start),
    "RevokeStart": (
        frozenset({"AllowedToStart"}),
        lambda s, v: {**_cancel_job(s, v), "job_id": None, "state": "NotAllowedToStart"},
    ),
    "Cancel": (
        frozenset({"NotAllowedToStart", "AllowedToStart"}),
        lambda s, v: {**_cancel_job(s, v), "state": "Aborted"},
    ),
    "Stop": (frozenset({"Running"}), lambda s, v: {**_cancel_job(s, v), "stop_requested": True}),
    "Abort": (frozenset({"AllowedToStart", "Running"}), _cancel_job),
    "Clear": (frozenset({"Ended", "Aborted"}), lambda s, v: {"cleared": True}),
}


def command(store: JobStore, name: str, job_order_id: str) -> int:
    """Apply a job order command; the ReturnStatus bits of the outcome."""
    if name in ("Pause", "Resume"):
        return ReturnStatus.COMMAND_NOT_SUPPORTED
    rec = store.get_resource(RESOURCE, job_order_id)
    if rec is None or rec.body["cleared"]:
        return ReturnStatus.UNKNOWN_JOB_ORDER_ID
    v = order_view(store, rec.body)
    states, action = _COMMANDS[name]
    if v.state not in states:
        return ReturnStatus.INVALID_JOB_ORDER_STATUS
    if name == "RevokeStart" and v.job is not None and v.job.state != "queued":
        return ReturnStatus.INVALID_JOB_ORDER_STATUS
    changes = action(store, v)
    if changes:
        store.update_resource(RESOURCE, job_order_id, {**rec.body, **changes})
    return ReturnStatus.NO_ERROR


def update_order(store: JobStore, job_order_id: str, params: list[dict[str, Any]],
                 request: JobRequestBase) -> int:  # fmt: skip
    """Replace the parameters of an order not yet started; ReturnStatus bits."""
    admitted(store, job_order_id, request)
    rec = store.get_resource(RESOURCE, job_order_id)
    if rec is None or rec.body["cleared"]:
        return ReturnStatus.UNKNOWN_JOB_ORDER_ID
    if order_view(store, rec.body).state != "NotAllowedToStart":
        return ReturnStatus.INVALID_JOB_ORDER_STATUS
    body = {**rec.body, "parameters": params, "request": request.model_dump(mode="json")}
    store.update_resource(RESOURCE, job_order_id, body)
    return ReturnStatus.NO_ERROR
