"""Rules a worker would enforce, checked at submit: a request that passes here does not fail
later for its inputs' form (the API answers 422 naming the field instead of a job failing).

- every number is finite (JSON ``NaN`` / ``Infinity`` are refused, anywhere in the body);
- ``timing``: every leg is (k >= 2) x 6 joint values, inside the robot's joint limits (the
  contract states both, api_schemas.kinds.timing, so pydantic refuses them first; kept
  here against the robot the worker loads), and each leg starts where the previous one
  ends (a rule no JSON schema can state: the field's description does);
- references: a stored part (not invalid), cell, thermogram; a succeeded job of the right
  kind for ``coverage_job_id`` / ``motion_job_id`` / ``calibration_job_id`` (a calibration
  that calibrated a camera);
- ``femu``: no file path in ``spec.measured`` (a CLI input).

What stays for the worker: what only running the job can tell (an unreachable viewpoint, a
mesh that fails the full check, a job deleted between submit and run), and ``femu``'s
"``material`` mode needs ``measured_thermogram_id``" (a cross-field rule of the schema's
owner, api_schemas.kinds.femu; today the job fails at once naming the field).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, JsonValue

from api_schemas.kinds.femu import FemuJobRequest
from api_schemas.kinds.timing import TimingJobRequest
from api_schemas.parts import StoredPartRef
from service.jobs.inputs import robot
from service.store import JobStore

__all__ = ["admission_errors"]

Error = dict[str, Any]
Loc = list[str | int]  # a field's path in the body: keys and list indices
# field -> (kinds it may name, a note on the rule)
_JOB_REFS = {
    "coverage_job_id": ("coverage", "inspection"),
    "motion_job_id": ("motion", "inspection"),
    "calibration_job_id": ("calibration",),
}


def _err(loc: Loc, msg: str, kind: str) -> Error:
    return {"loc": ["body", *loc], "msg": msg, "type": kind}


def _non_finite(value: JsonValue, loc: Loc, out: list[Error]) -> None:
    if isinstance(value, float):
        if not math.isfinite(value):
            where = ".".join(str(p) for p in loc)
            out.append(_err(loc, f"{where}: must be a finite number, got {value}", "finite_number"))
    elif isinstance(value, dict):
        for k, v in value.items():
            _non_finite(v, [*loc, k], out)
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _non_finite(v, [*loc, i], out)


def _timing_legs(legs: Sequence[Sequence[Sequence[float]]], out: list[Error]) -> None:
    lim = robot().limits
    previous: np.ndarray | None = None
    for i, leg in enumerate(legs):
        rows = [len(w) for w in leg]
        if len(leg) < 2 or any(n != lim.n_joints for n in rows):
            out.append(
                _err(
                    ["legs_rad", i],
                    f"legs_rad[{i}]: need >= 2 waypoints of {lim.n_joints} joint values (rad); "
                    f"got {len(leg)} waypoints of {sorted(set(rows))} values",
                    "leg_shape",
                )
            )
            previous = None
            continue
        w = np.asarray(leg, dtype=np.float64)
        if not np.isfinite(w).all():
            previous = None
            continue  # reported by the finite-number rule
        bad = np.argwhere((w < lim.lower - 1e-9) | (w > lim.upper + 1e-9))
        if bad.size:
            k, j = (int(x) for x in bad[0])
            out.append(
                _err(
                    ["legs_rad", i, k, j],
                    f"legs_rad[{i}][{k}][{j}] = {w[k, j]:g} rad is outside joint A{j + 1}'s "
                    f"limits [{lim.lower[j]:g}, {lim.upper[j]:g}] rad",
                    "joint_limit",
                )
            )
        if previous is not None and float(np.max(np.abs(w[0] - previous))) > 1e-9:
            out.append(
                _err(
                    ["legs_rad", i, 0],
                    f"legs_rad[{i}] must start where legs_rad[{i - 1}] ends",
                    "legs_disjoint",
                )
            )
        previous = w[-1]


def _job_ref(field: str, job_id: str, store: JobStore) -> Error | None:
    kinds = _JOB_REFS[field]
    rec = store.get_job(job_id)
    if rec is None or rec.kind not in kinds or rec.state != "succeeded" or rec.result is None:
        what = "no such job" if rec is None else f"a {rec.state} {rec.kind} job"
        return _err(
            [field],
            f"{field}: must name a succeeded {' or '.join(kinds)} job; {job_id} is {what}",
            "invalid_reference",
        )
    if field == "calibration_job_id" and rec.result.get("camera") is None:
        return _err(
            [field],
            f"calibration_job_id: job {job_id} calibrated no camera (it had no `observations`)",
            "invalid_reference",
        )
    return None


def _resources(body: BaseModel, store: JobStore, out: list[Error]) -> None:
    part = getattr(body, "part", None)
    if isinstance(part, StoredPartRef):
        stored = store.get_resource("part", part.part_id)
        if stored is None or stored.body.get("state") == "invalid":
            why = "is stored" if stored is None else "is valid: " + str(stored.body.get("error"))
            kind = "not_found" if stored is None else "invalid_part"
            out.append(_err(["part", "part_id"], f"no part {part.part_id} {why}", kind))
    for field, kind in (
        ("cell_id", "cell"),
        ("thermogram_id", "thermogram"),
        ("measured_thermogram_id", "thermogram"),
    ):
        ref = getattr(body, field, None)
        if ref is not None and store.get_resource(kind, ref) is None:
            out.append(_err([field], f"no {kind} {ref} is stored", "not_found"))


def _femu(body: FemuJobRequest, out: list[Error]) -> None:
    spec = body.spec
    if spec.measured is not None:
        out.append(
            _err(
                ["spec", "measured"],
                "spec.measured: a file path is a CLI input; upload the thermogram "
                "(POST /v1/thermograms) and give measured_thermogram_id",
                "cli_only",
            )
        )


def admission_errors(body: BaseModel, store: JobStore) -> list[Error]:
    """Every rule above that ``body`` (a validated job request) breaks, as FastAPI-style
    validation errors (``loc`` from ``body``); empty when the job may be queued."""
    out: list[Error] = []
    _non_finite(body.model_dump(), [], out)
    if isinstance(body, TimingJobRequest):
        _timing_legs(body.legs_rad, out)
    if isinstance(body, FemuJobRequest):
        _femu(body, out)
    _resources(body, store, out)
    for field in _JOB_REFS:
        ref = getattr(body, field, None)
        if ref is not None and (e := _job_ref(field, ref, store)) is not None:
            out.append(e)
    return out
