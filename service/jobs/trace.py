"""The trace of every job result: for whom (serial number, order, station, operator) and what
made it (software and contract version, the cell's calibration and registration, input hashes).

The worker adds it to each kind's result (``with_trace``); the job resource shows it as
``Job.trace``. Input hashes: ``request`` is the SHA-256 of the request's canonical JSON without
its traceability fields (the same inspection of another serial hashes alike); every stored
content the request names by its SHA-256 (a part's ``part_id``, a thermogram's id) is listed
under its field path as that id; every earlier job it names (``*_job_id``) under
``<path>:result`` as the SHA-256 of that job's canonical result (the calibration it used).
A kind whose result already carries a ``trace`` (measured_inspection: it adds the hash of the
part's mesh) keeps its own.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterator
from importlib.metadata import version
from typing import Any

from pydantic import BaseModel, JsonValue

from api_schemas.provenance import ProvenanceModel
from api_schemas.traceability import CONTRACT_VERSION, TraceabilityFields, TraceModel
from service.jobs.context import JobContext
from service.jobs.provenance import cell_provenance

__all__ = ["job_trace", "request_hash", "with_trace"]

_SHA256 = re.compile(r"^[0-9a-f]{64}$")


def _canonical(body: JsonValue) -> bytes:
    return json.dumps(body, sort_keys=True, separators=(",", ":")).encode()


def request_hash(request: BaseModel) -> str:
    """SHA-256 (hex) of the request's canonical JSON without its traceability fields."""
    body = request.model_dump(mode="json", exclude=set(TraceabilityFields.model_fields))
    return hashlib.sha256(_canonical(body)).hexdigest()


def _refs(body: JsonValue, path: str = "") -> Iterator[tuple[str, str]]:
    """(field path, value) of every ``*_id`` string field of ``body``, depth first."""
    if isinstance(body, dict):
        for key, value in sorted(body.items()):
            where = f"{path}.{key}" if path else key
            if isinstance(value, str) and key.endswith("_id"):
                yield where, value
            else:
                yield from _refs(value, where)
    elif isinstance(body, list):
        for k, value in enumerate(body):
            yield from _refs(value, f"{path}[{k}]")


def _input_hashes(request: BaseModel, ctx: JobContext) -> dict[str, str]:
    out = {"request": request_hash(request)}
    traced = set(TraceabilityFields.model_fields)
    for where, value in _refs(request.model_dump(mode="json", exclude=traced)):
        if _SHA256.match(value):  # content-addressed: the id is the hash of the bytes
            out[where] = value
        elif where.endswith("job_id"):
            rec = ctx.store.get_job(value)
            if rec is not None and rec.result is not None:
                out[f"{where}:result"] = hashlib.sha256(_canonical(rec.result)).hexdigest()
        elif where.endswith("cell_id"):
            cell = ctx.store.get_resource("cell", value)
            if cell is not None:
                out[f"{where}:body"] = hashlib.sha256(_canonical(cell.body)).hexdigest()
    return out


def job_trace(request: BaseModel, result: dict[str, Any], ctx: JobContext) -> TraceModel:
    """The trace of ``result`` (a kind's result as JSON) of ``request``."""
    block = result.get("provenance")
    if block is not None:  # the kinds that load a cell state what it was built from
        provenance: ProvenanceModel | None = ProvenanceModel.model_validate(block)
    else:
        provenance = cell_provenance(
            getattr(request, "cell_id", None), ctx, getattr(request, "calibration_job_id", None)
        )
    return TraceModel(
        **request.model_dump(include=set(TraceabilityFields.model_fields)),
        software_version=version("thermoplan"),
        contract_version=CONTRACT_VERSION,
        provenance=provenance,
        input_hashes=_input_hashes(request, ctx),
    )


def with_trace(request: BaseModel, result: dict[str, Any], ctx: JobContext) -> dict[str, Any]:
    """``result`` with its ``trace`` (a kind's own trace is kept)."""
    if "trace" in result:
        return result
    return {**result, "trace": job_trace(request, result, ctx).model_dump(mode="json")}
