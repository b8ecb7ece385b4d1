"""Job orders and job responses as the companion specification's structures.

A response's ``JobResponseData`` carries ``JobId`` (the REST job id), ``JobUrl`` (its REST
resource), ``Verdict`` (accepted / rejected / needs_review, once ended) and one parameter per
judged criterion: ID ``<scope>/<criterion>`` (e.g. ``part/max_defect_area_m2``), Value the
measured figure (Double, SI; absent when not measured), Subparameters ``Limit`` (Double),
``Outcome`` (pass / fail / uncertain / not_measured) and, for a wall limit whose scatter was
measured, ``Uncertainty`` (Double, the figure's 1-sigma scatter, SI).
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from asyncua import ua

from service.opcua.model import ENDED_SUBSTATES, STATE_NUMBERS
from service.opcua.receiver import OrderView
from service.opcua.structures import (
    ISA95JobOrderAndStateDataType,
    ISA95JobOrderDataType,
    ISA95JobResponseDataType,
    ISA95ParameterDataType,
    ISA95StateDataType,
    structure,
)
from service.store import JobRecord

__all__ = ["job_order", "job_response", "job_state", "order_and_state", "parameter", "state_of_job"]


def _time(t: float | None) -> dt.datetime | None:
    return None if t is None else dt.datetime.fromtimestamp(t, tz=dt.UTC)


def parameter(pid: str, value: str | bool | int | float | None,
              subparameters: list[ISA95ParameterDataType] | None = None) -> ISA95ParameterDataType:  # fmt: skip
    """An ``ISA95ParameterDataType``."""
    if isinstance(value, bool):
        variant = ua.Variant(value, ua.VariantType.Boolean)
    elif isinstance(value, int):
        variant = ua.Variant(value, ua.VariantType.Int64)
    elif isinstance(value, float):
        variant = ua.Variant(value, ua.VariantType.Double)
    elif value is None:
        variant = ua.Variant()
    else:
        variant = ua.Variant(str(value), ua.VariantType.String)
    return structure("ISA95ParameterDataType")(ID=pid, Value=variant, Subparameters=subparameters)


def job_state(idx: int, state: str, substate: str | None) -> list[ISA95StateDataType]:
    """``ISA95StateDataType[]``: the state, then its substate (Ended/Completed)."""
    out = []
    path: list[str] = [state] if substate is None else [state, substate]
    numbers = [STATE_NUMBERS[state]] + ([] if substate is None else [ENDED_SUBSTATES[substate]])
    for depth, (name, number) in enumerate(zip(path, numbers, strict=True)):
        elements = [
            ua.RelativePathElement(
                ReferenceTypeId=ua.NodeId(ua.Int32(ua.ObjectIds.HasComponent)),
                IsInverse=False,  # type: ignore[arg-type]  # ua.Boolean is bool on the wire
                TargetName=ua.QualifiedName(p, idx),
            )
            for p in path[: depth + 1]
        ]
        out.append(
            structure("ISA95StateDataType")(
                BrowsePath=ua.RelativePath(Elements=elements),
                StateText=ua.LocalizedText(name, "en"),
                StateNumber=ua.UInt32(number),
            )
        )
    return out


def state_of_job(job: JobRecord) -> tuple[str, str | None]:
    """The ISA-95 state of a REST job that no job order made."""
    state = {"queued": "AllowedToStart", "running": "Running", "succeeded": "Ended"}.get(
        job.state, "Aborted"
    )
    return state, ("Completed" if state == "Ended" else None)


def job_order(body: dict[str, Any]) -> ISA95JobOrderDataType:
    """The stored order as an ``ISA95JobOrderDataType``."""
    return structure("ISA95JobOrderDataType")(
        JobOrderID=body["job_order_id"],
        WorkMasterID=[structure("ISA95WorkMasterDataType")(ID=body["work_master"])],
        JobOrderParameters=[parameter(p["id"], p["value"]) for p in body["parameters"]],
    )


def order_and_state(idx: int, v: OrderView) -> ISA95JobOrderAndStateDataType:
    """``ISA95JobOrderAndStateDataType`` of one order (an entry of JobOrderList)."""
    return structure("ISA95JobOrderAndStateDataType")(
        JobOrder=job_order(v.body), State=job_state(idx, v.state, v.substate)
    )


def _result_data(job: JobRecord) -> list[ISA95ParameterDataType]:
    data = [parameter("JobId", job.id), parameter("JobUrl", f"/v1/jobs/{job.id}")]
    verdict = (job.result or {}).get("verdict")
    if verdict is None:
        return data
    data.append(parameter("Verdict", verdict["verdict"]))
    for c in verdict["criteria"]:
        subs = [parameter("Limit", float(c["limit"])), parameter("Outcome", c["outcome"])]
        if c.get("uncertainty") is not None:
            subs.append(parameter("Uncertainty", float(c["uncertainty"])))
        measured = None if c["measured"] is None else float(c["measured"])
        data.append(parameter(f"{c['scope']}/{c['criterion']}", measured, subs))
    return data


def job_response(idx: int, job_order_id: str, state: str, substate: str | None,
                 job: JobRecord | None) -> ISA95JobResponseDataType:  # fmt: skip
    """``ISA95JobResponseDataType`` of an order (or of a REST job, by its id)."""
    return structure("ISA95JobResponseDataType")(
        JobResponseID=f"{job_order_id}.response",
        JobOrderID=job_order_id,
        StartTime=None if job is None else _time(job.started_at),
        EndTime=None if job is None else _time(job.finished_at),
        JobState=job_state(idx, state, substate),
        JobResponseData=[] if job is None else _result_data(job),
    )
